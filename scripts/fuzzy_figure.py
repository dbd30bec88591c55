"""Draw docs/fuzzy.png: the fuzzy law's memberships and its built-in rule bases' surfaces
(docs/fusion.md §4.3). Needs matplotlib (the ``plot`` extra).

    python scripts/fuzzy_figure.py [OUT.png]
"""

from __future__ import annotations

import sys

import numpy as np


def main(out: str = "docs/fuzzy.png") -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from navfusion.context_laws import DEFAULT_RULES
    from navfusion.fuzzy import DEFAULT_TERMS, compile_rule_base, membership, parse_rule_base

    base = {"d": 5.0, "goal_distance": 5.0, "goal_bearing_deg": 0.0, "front": 5.0,
            "left": 5.0, "right": 5.0, "corridor": 1.0, "goal_offset": 0.0, "progress": 0.2}
    fig, axes = plt.subplots(2, 3, figsize=(13, 7.5))
    for ax, (var, lo, hi, unit) in zip(axes[0], [("goal_bearing_deg", 0, 180, "deg"),
                                                  ("front", 0, 3, "m"),
                                                  ("goal_offset", 0, 0.8, "m")], strict=True):
        xs = np.linspace(lo, hi, 400)
        for term, mf in DEFAULT_TERMS[var].items():
            ax.plot(xs, [membership(x, *mf) for x in xs], label=term)
        ax.set_title(f"memberships: {var}")
        ax.set_xlabel(unit)
        ax.set_ylim(-0.05, 1.05)
        ax.legend(fontsize=8)

    goal = compile_rule_base(parse_rule_base(DEFAULT_RULES["goal"]), {"v": 1.0, "w": 1.0})
    corr = compile_rule_base(parse_rule_base(DEFAULT_RULES["corridor"]), {"v": 1.0, "w": 1.0})

    def surface(ax, f, ch, xv, xs, yv, ys, fixed, title):
        z = np.array([[f({**base, **fixed, xv: x, yv: y})[ch] for x in xs] for y in ys])
        im = ax.pcolormesh(xs, ys, z, shading="auto", vmin=0.0, vmax=1.0, cmap="viridis")
        fig.colorbar(im, ax=ax, label="information scale")
        ax.set_xlabel(xv)
        ax.set_ylabel(yv)
        ax.set_title(title, fontsize=10)

    b = np.linspace(0, 180, 91)
    ax = axes[1][0]
    for fixed, style in (({"front": 2.0, "progress": 0.2}, "-"),
                         ({"front": 0.6, "progress": 0.0}, "--")):
        sv = [goal({**base, **fixed, "goal_bearing_deg": x}) for x in b]
        lab = f"front {fixed['front']:g} m, progress {fixed['progress']:g} m/s"
        ax.plot(b, [s[0] for s in sv], style, color="tab:blue", label=f"s_v, {lab}")
        ax.plot(b, [s[1] for s in sv], style, color="tab:red", label=f"s_w, {lab}")
    ax.set_xlabel("goal_bearing_deg")
    ax.set_ylabel("information scale")
    ax.set_title("goal: s_v and s_w over the bearing", fontsize=10)
    ax.legend(fontsize=7)
    surface(axes[1][1], goal, 1, "goal_bearing_deg", b, "front", np.linspace(0.2, 3.0, 57),
            {"progress": 0.0}, "goal: s_w (progress 0: stalled)")
    surface(axes[1][2], corr, 1, "goal_distance", np.linspace(0, 8, 81), "goal_offset",
            np.linspace(0, 0.8, 41), {}, "corridor: s_w (= s_v)")
    fig.suptitle("fuzzy covariance law: built-in terms and rule bases (docs/fusion.md §4.3)")
    fig.tight_layout()
    fig.savefig(out, dpi=80)
    sys.stdout.write(out + "\n")


if __name__ == "__main__":
    main(*sys.argv[1:])

"""Covariance-law registry, presets and spec validation."""

from __future__ import annotations

import dataclasses
import math

import pytest

from navfusion import (
    CONTROLLERS,
    FUSION_METHOD_DOCS,
    FUSION_METHODS,
    LAWS,
    ControllerSpec,
    FusionSpec,
    LawSpec,
    LimitsSpec,
    build_loop,
    check_spec,
    describe_laws,
    make_law,
    preset,
    validate_spec,
)
from navfusion.registry import ControllerInfo


def test_registry_has_the_required_laws_with_units_and_ranges():
    for name in ("constant", "distance", "inverse_distance", "estimator"):
        info = LAWS[name]
        assert info.doc
        for p in info.params:
            assert p.unit is not None
            assert p.min <= p.default <= p.max, (name, p.name)
            assert p.doc
    assert {p.name for p in LAWS["inverse_distance"].params} >= {"activation", "sigma_v",
                                                                 "sigma_w"}
    text = describe_laws()
    for name in LAWS:
        assert name in text


def test_methods_and_controllers_registries():
    assert set(FUSION_METHODS) == {"dif", "kf", "switching", "priority", "average"}
    assert set(FUSION_METHOD_DOCS) == set(FUSION_METHODS)
    for name in ("goal", "avoid", "corridor", "flow"):
        c = CONTROLLERS[name]
        assert c.default_law in c.allowed_laws
        assert all(a in LAWS for a in c.allowed_laws)
    assert CONTROLLERS["flow"].available
    assert CONTROLLERS["flow"].default_law == "flow_quality"


def test_constant_law():
    law = make_law(LawSpec("constant", {"sigma_v": 0.1, "sigma_w": 0.5}))
    assert law(None, None, None) == pytest.approx((100.0, 4.0))
    law = make_law(LawSpec("constant", {"sigma_v": math.inf}))
    assert law(3.0, None, None)[0] == 0.0  # inf sigma = no opinion


def test_distance_law_is_the_seed_variance_equals_distance_in_mm():
    law = make_law(LawSpec("distance", {}))
    iv, iw = law(1.0, None, None)  # 1 m = 1000 mm -> variance 1000 (mm/s)^2, 1000 (deg/s)^2
    assert 1.0 / iv == pytest.approx(1000.0 * 1e-6)
    assert 1.0 / iw == pytest.approx(1000.0 * math.radians(1.0) ** 2)
    near, far = law(0.5, None, None), law(2.0, None, None)
    assert near[0] == pytest.approx(4.0 * far[0])  # closer = more information
    assert law(None, None, None) == (0.0, 0.0)
    assert math.isfinite(law(0.0, None, None)[0])


def test_inverse_distance_ramp():
    law = make_law(LawSpec("inverse_distance", {"activation": 1.5}))
    assert law(1.5, None, None) == (0.0, 0.0)
    assert law(3.0, None, None) == (0.0, 0.0)
    iv, iw = law(0.6, None, None)
    # at 0.6 m, g = 1/0.6 - 1/1.5 = 1.0: the same information as the goal's defaults
    assert iv == pytest.approx(1 / 0.05**2)
    assert iw == pytest.approx(1 / 0.3**2)
    assert law(0.01, None, None) == law(0.15, None, None)  # clamped at d_min
    assert law(0.3, None, None)[1] > law(0.6, None, None)[1]


def test_estimator_law():
    law = make_law(LawSpec("estimator", {"sigma_w_floor": 0.05, "sigma_v": 0.2}))
    iv, iw = law(None, None, 0.01)
    assert iv == pytest.approx(25.0)
    assert iw == pytest.approx(1.0 / (0.01 + 0.0025))
    assert law(None, None, None) == (0.0, 0.0)


def test_unknown_law_is_refused_by_name():
    with pytest.raises(ValueError, match="unknown covariance law 'nope'"):
        make_law(LawSpec("nope", {}))


@pytest.mark.parametrize("name", ["default", "seed"])
def test_presets_are_valid_and_build(name, p2dx_params):
    spec = preset(name)
    assert validate_spec(spec) == []
    build_loop(spec, p2dx_params, (1.0, 0.0), 0.2)


def test_unknown_preset():
    with pytest.raises(ValueError, match="unknown fusion preset"):
        preset("fancy")


def _with(spec: FusionSpec, name: str, **changes) -> FusionSpec:
    ctrls = tuple(
        dataclasses.replace(c, **changes) if c.name == name else c for c in spec.controllers
    )
    return dataclasses.replace(spec, controllers=ctrls)


def test_validation_names_controller_law_and_param():
    spec = preset("default")
    bad = _with(spec, "avoid", law=LawSpec("inverse_distance", {"activation": 0.05}))
    assert validate_spec(bad) == [
        (("fusion", "controllers", "avoid", "covariance", "activation"),
         "0.05 m is outside the valid range [0.2, 10] m")
    ]
    assert str(validate_spec(bad)[0]).startswith(
        "fusion.controllers.avoid.covariance.activation: 0.05 m"
    )

    (path, msg), = validate_spec(_with(spec, "goal", law=LawSpec("distance", {})))
    assert path == ("fusion", "controllers", "goal", "covariance", "law")
    assert "does not apply to controller 'goal'" in msg

    (path, msg), = validate_spec(_with(spec, "goal", law=LawSpec("constant", {"sigma": 1.0})))
    assert path == ("fusion", "controllers", "goal", "covariance", "sigma")
    assert msg.startswith("unknown parameter 'sigma' of law 'constant'")

    (path, msg), = validate_spec(_with(spec, "goal", gains={"v_max": 9.0}))
    assert (path, msg) == (("fusion", "controllers", "goal", "v_max"),
                           "9 m/s is outside the valid range [0.01, 2.2] m/s")

    (path, msg), = validate_spec(_with(spec, "goal", gains={"kw": 1.0}))
    assert path == ("fusion", "controllers", "goal", "kw")
    assert msg.startswith("unknown gain 'kw' of controller 'goal'; did you mean 'k_w'?")

    msgs = validate_spec(_with(spec, "avoid", law=LawSpec("inverse_distance",
                                                          {"d_min": 1.0, "activation": 0.5})))
    assert any("must be below activation" in m for _, m in msgs)

    (path, msg), = validate_spec(_with(spec, "goal", law=LawSpec("constant", {"sigma_v": "x"})))
    assert msg == "must be a number (m/s), got the text 'x'"
    assert str(validate_spec(_with(spec, "goal", weight="x"))[0]) == (
        "fusion.controllers.goal.weight must be a number, got the text 'x'"
    )
    (path, msg), = validate_spec(_with(spec, "goal", priority=1.5))
    assert path[-1] == "priority"
    assert msg.startswith("must be an integer")


def test_validation_states_ranges_in_the_file_keys_unit():
    spec = preset("default")
    fast = dataclasses.replace(spec.limits, max_turn_rate_rad_s=math.radians(1000.0))
    assert validate_spec(dataclasses.replace(spec, limits=fast)) == [
        (("limits", "max_turn_rate_deg"),
         "1000 deg/s is outside the valid range [0, 504.203] deg/s")
    ]
    (path, msg), = validate_spec(dataclasses.replace(spec, accel_w_rad_s2=math.radians(5000.0)))
    assert path == ("fusion", "accel_w_deg")
    assert msg == "5000 deg/s^2 is outside the valid range [0.0572958, 2864.79] deg/s^2"
    with pytest.raises(ValueError, match=r"limits.max_turn_rate_deg: 1000 deg/s is outside"):
        check_spec(dataclasses.replace(spec, limits=fast))


def test_validation_of_method_limits_and_flow():
    spec = preset("default")
    (path, msg), = validate_spec(dataclasses.replace(spec, method="vote"))
    assert path == ("fusion", "method")
    assert msg.startswith("unknown fusion method 'vote'")
    bad = dataclasses.replace(spec, limits=LimitsSpec(stop_distance_m=1.0, slow_distance_m=0.5))
    assert validate_spec(bad) == [
        (("limits", "slow_distance"), "0.5 m must be above stop_distance 1 m")
    ]
    # a documented controller that cannot run yet is refused with its reason
    CONTROLLERS.register(ControllerInfo(
        "lidar_test", "a controller without its sensor (test)", (), default_law="constant",
        allowed_laws=("constant",), available=False,
        unavailable_reason="future work: no lidar input"))
    try:
        lidar = dataclasses.replace(spec, controllers=(
            *spec.controllers, ControllerSpec("lidar_test", LawSpec("constant"))))
        msgs = validate_spec(lidar)
        assert msgs == [(("fusion", "controllers", "lidar_test"),
                         "future work: no lidar input")]
        disabled = dataclasses.replace(spec, controllers=(
            *spec.controllers, ControllerSpec("lidar_test", LawSpec("constant"), enabled=False)))
        assert validate_spec(disabled) == []
        with pytest.raises(ValueError, match="fusion.controllers.lidar_test"):
            build_loop(lidar, None, (0, 0), 0.1)  # type: ignore[arg-type]
    finally:
        CONTROLLERS.unregister("lidar_test")
    flow = dataclasses.replace(
        spec, controllers=(*spec.controllers, ControllerSpec("flow", LawSpec("flow_quality"))))
    assert validate_spec(flow) == []
    none = dataclasses.replace(spec, controllers=())
    assert validate_spec(none) == [(("fusion", "controllers"), "no controller given")]

"""The connection handshake (pioneer-protocol.md §2.2, §2.3), written against Transport + Clock.

Stages, each with its own deadline and its own :class:`~p2dx.errors.SyncError` stage name:
``PREAMBLE`` (optional ``WMS2\\r`` for old radio modems, then a 200 ms drain), ``SYNC0`` →
``SYNC1`` → ``SYNC2`` (each sent only after the previous echo; a SIP in reply means a previous
client left the robot open: CLOSE int 1, drain 200 ms, start again — over TCP to MobileSim the
CLOSE ends the session, so the caller's ``reopen`` is used), optional baud sweep on serial,
``OPEN`` (int 1), ``CONFIG`` (int 1, re-requested every 200 ms for up to 1 s; a robot without
CONFIG is tolerated) and the optional ``HOSTBAUD`` switch, verified by a PULSE.
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from dataclasses import dataclass, field

from p2dx.errors import LinkClosed, SyncError, TransportError
from p2dx.linkio import LinkIO, hexdump
from p2dx.params import ModelParams, known_models, model_params
from p2dx.protocol.commands import BAUD_CODES, Cmd, encode_command
from p2dx.protocol.packet import Packet
from p2dx.protocol.sip import Config, Identity, decode_config, decode_identity
from p2dx.transport_base import Transport

log = logging.getLogger("p2dx.handshake")

PREAMBLE = b"WMS2\r"
SWEEP_ORDER = (9600, 38400, 19200, 115200, 57600)
"""Baud sweep order (p2os); the requested rate is always tried first."""

SYNC = [encode_command(i) for i in range(3)]
OPEN_1 = encode_command(Cmd.OPEN, 1)
CLOSE_1 = encode_command(Cmd.CLOSE, 1)
CONFIG_1 = encode_command(Cmd.CONFIG, 1)
PULSE = encode_command(Cmd.PULSE)
SIP_TYPES = (0x32, 0x33)

_HINT = "is the robot on, and the cable in the HOST port?"


@dataclass
class HandshakeResult:
    """What the handshake learned."""

    identity: Identity
    params: ModelParams
    config: Config | None
    baud: int
    """Line speed in use after the handshake (0 for TCP)."""
    early: list[Packet] = field(default_factory=list)
    """Packets (SIPs) received after OPEN, for the session to consume in order."""
    recovered: int = 0
    """How many times a robot left open was closed and resynchronised."""
    model_warning: str | None = None


def choose_params(identity: Identity, model: str | None) -> tuple[ModelParams, str | None]:
    """Model parameters: ``model`` if given, else the SYNC2 subclass, else p2dx with a warning."""
    if model:
        return model_params(model), None
    sub = (identity.subclass or "").strip().lower()
    try:
        return model_params(sub), None
    except KeyError:
        msg = (
            f"robot subclass {identity.subclass!r} is unknown "
            f"(known: {', '.join(known_models())}); "
            "using p2dx conversion factors (pass model=... to choose)"
        )
        log.warning(msg)
        return model_params("p2dx"), msg


def handshake(
    io: LinkIO,
    *,
    model: str | None = None,
    preamble: bool | None = None,
    tries: int = 5,
    sync_timeout_s: float = 1.0,
    baud_sweep: bool = False,
    switch_baud: bool = True,
    config_timeout_s: float = 1.0,
    open_timeout_s: float = 1.5,
    reopen: Callable[[], Transport] | None = None,
    max_recoveries: int = 3,
) -> HandshakeResult:
    """Synchronise with the robot on ``io`` and open it; return what it reported.

    Args:
        io: the link (transport, clock, framer); left open and ready for the session.
        model: force a parameter set (``p2dx``, ``p2de``, ``p3dx`` ...) instead of the subclass.
        preamble: send ``WMS2\\r`` first (None: only on serial links, as ARIA does).
        tries: SYNC attempts per stage (and per baud when sweeping).
        sync_timeout_s: how long to wait for each echo (s).
        baud_sweep: on serial, also try 38400, 19200, 115200, 57600 if nobody answers.
        switch_baud: allow the HOSTBAUD switch when CONFIG's AUTOBAUD == 2.
        config_timeout_s: how long to keep asking for CONFIG (s); none is tolerated.
        open_timeout_s: how long after OPEN to wait for the first SIP (s).
        reopen: returns a fresh transport when the robot closed the link (MobileSim after CLOSE).
        max_recoveries: give up after closing a robot left open this many times.

    Raises:
        SyncError: ``stage`` names the step that failed; the message says what was heard.
    """
    clock = io.clock
    serial = io.transport.is_serial
    if preamble is None:
        preamble = serial
    if preamble:
        _write(io, PREAMBLE, "PREAMBLE")
        _drain(io, 0.2, "PREAMBLE", reopen)

    bauds = [io.transport.baud] if serial else [0]
    if serial and baud_sweep:
        bauds += [b for b in SWEEP_ORDER if b != bauds[0]]
    recovered = 0
    identity: Identity | None = None
    for bi, baud in enumerate(bauds):
        if bi > 0:
            log.info("no answer; trying %d baud", baud)
            io.transport.set_baud(baud)
            io.framer.feed(b"")
        try:
            identity, recovered = _sync(
                io, tries, sync_timeout_s, reopen, max_recoveries, recovered
            )
            break
        except _NoAnswer as na:
            if bi + 1 < len(bauds):
                continue
            at = (
                f"at {baud} baud"
                if len(bauds) == 1
                else f"at {', '.join(str(b) for b in bauds)} baud"
            )
            if not serial:
                at = f"on {io.transport.description}"
            heard = f"; heard: {na.heard}" if na.heard else "; heard nothing"
            raise SyncError(
                na.stage,
                f"no answer to {na.stage} {at} after {tries} tries: {_HINT}{heard}",
            ) from None
    assert identity is not None
    params, warning = choose_params(identity, model)
    log.info(
        "robot %r class %r subclass %r; using %s parameters",
        identity.name,
        identity.robot_class,
        identity.subclass,
        params.name,
    )

    # OPEN, then CONFIG (re-requested every 200 ms).
    _write(io, OPEN_1, "OPEN")
    early: list[Packet] = []
    config: Config | None = None
    t_open = clock.now()
    deadline = t_open + config_timeout_s
    next_req = t_open
    while clock.now() < deadline and config is None:
        if clock.now() >= next_req:
            _write(io, CONFIG_1, "CONFIG")
            next_req = clock.now() + 0.2
        pkts = _read(io, min(next_req, deadline), "CONFIG", reopen=None)
        for p in pkts:
            if p.type == 0x20 and config is None:
                config = decode_config(p)
            elif p.type in SIP_TYPES:
                early.append(p)
    if config is None:
        log.warning("no CONFIG packet within %.1f s; using the model's limits", config_timeout_s)
    elif config.problem:
        log.warning("CONFIG packet: %s", config.problem)

    if not any(p.type in SIP_TYPES for p in early):
        first_deadline = t_open + max(open_timeout_s, config_timeout_s)
        while clock.now() < first_deadline and not early:
            early.extend(p for p in _read(io, first_deadline, "OPEN", None) if p.type in SIP_TYPES)
        if not early:
            raise SyncError(
                "OPEN",
                f"robot answered SYNC2 ({identity.name!r}) but sent no SIP within "
                f"{max(open_timeout_s, config_timeout_s):.1f} s of OPEN"
                + (f"; heard: {io.heard_hex()}" if io.heard else ""),
            )

    baud = io.transport.baud
    if (
        switch_baud
        and serial
        and config is not None
        and config.autobaud == 2
        and params.switch_to_baud > baud
        and params.switch_to_baud in BAUD_CODES
    ):
        baud = _switch_baud(io, baud, params.switch_to_baud, early)
    return HandshakeResult(identity, params, config, baud, early, recovered, warning)


class _NoAnswer(Exception):
    def __init__(self, stage: str, heard: str) -> None:
        super().__init__(stage)
        self.stage = stage
        self.heard = heard


def _write(io: LinkIO, data: bytes, stage: str) -> None:
    try:
        io.write(data)
    except TransportError as exc:
        raise SyncError(
            stage, f"{stage}: cannot write to {io.transport.description}: {exc}"
        ) from exc


def _read(
    io: LinkIO, deadline: float, stage: str, reopen: Callable[[], Transport] | None
) -> list[Packet]:
    try:
        left = deadline - io.clock.now()
        return io.read(max(0.0, min(left, 0.05))) if left > 0 else []
    except LinkClosed as exc:
        raise SyncError(stage, f"link closed by the other end during {stage}: {exc}") from exc
    except TransportError as exc:
        raise SyncError(stage, f"{stage}: {exc}") from exc


def _drain(io: LinkIO, seconds: float, stage: str, reopen: Callable[[], Transport] | None) -> int:
    """Discard input for ``seconds``; answer every SIP with CLOSE. Returns SIPs seen."""
    deadline = io.clock.now() + seconds
    sips = 0
    while io.clock.now() < deadline:
        try:
            pkts = io.read(min(0.05, deadline - io.clock.now()))
        except LinkClosed:
            if reopen is None:
                raise SyncError(
                    stage,
                    f"the robot on {io.transport.description} closed the link on CLOSE "
                    "(MobileSim does this); reconnect needed",
                ) from None
            log.info("link closed after CLOSE (simulator); reopening %s", io.transport.description)
            try:
                io.transport.close()
            except Exception:
                pass
            io.replace_transport(reopen())
            return sips
        for p in pkts:
            if p.type in SIP_TYPES:
                sips += 1
                if sips <= 5:
                    _write(io, CLOSE_1, stage)
    return sips


def _sync(
    io: LinkIO,
    tries: int,
    timeout_s: float,
    reopen: Callable[[], Transport] | None,
    max_recoveries: int,
    recovered: int,
) -> tuple[Identity, int]:
    clock = io.clock
    k = 0
    misses = 0
    io.heard.clear()
    while True:
        stage = f"SYNC{k}"
        _write(io, SYNC[k], stage)
        deadline = clock.now() + timeout_s
        reply: Packet | None = None
        while reply is None and clock.now() < deadline:
            pkts = _read(io, deadline, stage, reopen)
            # Ignore late duplicate echoes of earlier stages (a retried SYNC answered twice).
            pkts = [p for p in pkts if not (p.type < k and not p.payload)]
            if pkts:
                # A sync echo or identity is what we wait for; otherwise the first packet.
                want = [p for p in pkts if p.type == k]
                reply = want[0] if want else pkts[0]
        if reply is None:
            misses += 1
            if misses >= tries:
                raise _NoAnswer(stage, io.heard_hex())
            continue
        if reply.type == k and (k < 2 or reply.payload):
            if k == 2:
                ident = decode_identity(reply)
                if ident.problem:
                    log.warning("SYNC2 reply: %s (%s)", ident.problem, hexdump(reply.payload))
                return ident, recovered
            k += 1
            misses = 0
            continue
        if reply.type in SIP_TYPES:
            recovered += 1
            if recovered > max_recoveries:
                raise SyncError(
                    stage,
                    f"robot keeps streaming SIPs (type 0x{reply.type:02X}) after {max_recoveries} "
                    "CLOSE attempts: another program may be connected to it",
                )
            log.warning(
                "robot was left open (SIP 0x%02X in reply to %s): closing and resynchronising",
                reply.type,
                stage,
            )
            _write(io, CLOSE_1, stage)
            _drain(io, 0.2, stage, reopen)
            k, misses = 0, 0
            continue
        # Unexpected type (0xFF reset notice, stale CONFIG, echo of another stage): start over.
        log.info("unexpected reply 0x%02X to %s; restarting at SYNC0", reply.type, stage)
        _drain(io, 0.2, stage, reopen)
        misses += 1
        if misses >= tries:
            raise SyncError(
                stage,
                f"no valid answer to {stage} after {tries} tries "
                f"(last reply type 0x{reply.type:02X}"
                f"); heard: {io.heard_hex()}",
            )
        k = 0


def _switch_baud(io: LinkIO, old: int, new: int, early: list[Packet]) -> int:
    """HOSTBAUD switch (ARIA §2.3 step 5); returns the baud in use afterwards."""
    clock = io.clock
    early.extend(io.read_until(clock.now() + 0.01))
    _write(io, encode_command(Cmd.HOSTBAUD, BAUD_CODES[new]), "HOSTBAUD")
    io.read_until(clock.now() + 0.01)
    io.transport.set_baud(new)
    io.read_until(clock.now() + 0.01)
    _write(io, PULSE, "HOSTBAUD")
    deadline = clock.now() + 0.9
    while clock.now() < deadline:
        pkts = _read(io, deadline, "HOSTBAUD", None)
        if pkts:
            early.extend(p for p in pkts if p.type in SIP_TYPES)
            log.info("switched host baud %d -> %d", old, new)
            return new
    log.warning("no packet at %d baud after HOSTBAUD; staying at %d", new, old)
    io.transport.set_baud(old)
    return old

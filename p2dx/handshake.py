"""The connection handshake (docs/protocol.md §2.2, §2.3), written against Transport + Clock.

Stages, each with its own deadline and its own :class:`~p2dx.errors.SyncError` stage name:
``PREAMBLE`` (optional ``WMS2\\r`` for old radio modems, then a 200 ms drain), ``SYNC0`` →
``SYNC1`` → ``SYNC2`` (each sent only after the previous echo; a SIP in reply means a previous
client left the robot open: CLOSE int 1, drain 200 ms, start again — over TCP to MobileSim the
CLOSE ends the session, so the caller's ``reopen`` opens a new one and SYNC0 starts again; no
answer: ARIA's dislodge, CLOSE int 1 at every baud after two silent SYNCs on serial and OPEN
int 1 after more than three), optional baud sweep on serial,
``OPEN`` (int 1, re-sent every 300 ms until the first SIP, so one corrupted OPEN does not fail
the connection), ``CONFIG`` (int 1, re-requested every 200 ms for up to 1 s; a robot without
CONFIG is tolerated) and the optional ``HOSTBAUD`` switch, verified by a PULSE. An echoing link
(loopback plug, ``loop://``) is recognised at SYNC2, whose echo is empty where a robot sends its
identity: "the port echoes what we send (loopback?)".

Over 400 lines on purpose: the stages share one deadline/retry/recovery state (a SIP in reply
at any stage restarts from SYNC0 after a CLOSE), and ARIA's recovery steps are spelled out one
by one, each with the reason it exists, rather than folded into a generic retry loop.
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from dataclasses import dataclass, field

from p2dx.errors import LinkClosed, SyncError, TransportError, UnknownModel
from p2dx.linkio import LinkIO, hexdump
from p2dx.params import ModelParams, known_models, model_params
from p2dx.protocol.commands import BAUD_CODES, Cmd, encode_command
from p2dx.protocol.packet import Packet
from p2dx.protocol.sip import SIP_TYPES, Config, Identity, decode_config, decode_identity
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

_HINT = "is the robot on, and the cable in the HOST port?"

OPEN_RETRY_S = 0.3
"""OPEN is re-sent this often (s, three SIP cycles) until the first SIP arrives, within the
OPEN deadline: one corrupted OPEN must not fail the connection."""

ECHOES_TO_GIVE_UP = 2
"""SYNC2 attempts answered only by our own SYNC2 (an empty type-2 packet: a real robot always
sends its identity) before the handshake says the port echoes (a loopback plug, ``loop://``,
an echoing modem)."""

ECHO_MESSAGE = "the port echoes what we send (loopback?)"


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
    """Model parameters: ``model`` if given, else the SYNC2 subclass, else p2dx with a warning.

    The warning (also :attr:`HandshakeResult.model_warning`, ``Robot.model_warning`` and a
    ``model_fallback`` event) names the subclass. A ``-sh`` subclass (ARCOS "SH" firmware)
    is deliberately not mapped to its base model: ARIA's ``p3dx-sh.p`` reads positions and
    velocities in mm (DistConvFactor 1.0, not p3dx's 0.485), and no SH unit is verified here.
    """
    if model:
        return model_params(model), None
    sub = (identity.subclass or "").strip().lower()
    try:
        return model_params(sub), None
    except UnknownModel:
        msg = (
            f"robot subclass {identity.subclass!r} is unknown "
            f"(known: {', '.join(known_models())}); "
            "using p2dx conversion factors (pass model=... to choose)"
        )
        if sub.endswith("-sh"):
            msg += (
                "; SH (ARCOS) firmware reports other units than its base model "
                "(ARIA's p3dx-sh.p: 1 mm per position unit) and is unverified with this driver"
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
    dislodge: bool = True,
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
        reopen: returns a fresh transport when the robot closed the link (MobileSim ends the
            TCP session on CLOSE); without it such a close is a :class:`SyncError`.
        max_recoveries: give up after closing a robot left open this many times.
        dislodge: ARIA's no-answer steps (§2.3 step 2): after the first two SYNCs got
            nothing, on serial send CLOSE int 1 at 9600, 38400, 115200, 19200 and 57600 baud
            and return to the starting baud; after more than 3 misses in a row send OPEN int 1
            before each further SYNC (a robot connected but not open).

    Raises:
        SyncError: ``stage`` names the step that failed; the message says what was heard.
        Cancelled: :meth:`LinkIO.cancel` was called (the Robot is closing).

    If the handshake fails or is interrupted (also KeyboardInterrupt) after it may have
    opened the robot, CLOSE int 1 is sent (best effort) before the exception propagates.
    """
    try:
        try:
            return _handshake(
                io, model, preamble, tries, sync_timeout_s, baud_sweep, switch_baud,
                config_timeout_s, open_timeout_s, reopen, max_recoveries, dislodge,
            )
        except _PeerClosed as pc:
            raise _closed_error(io, pc, False) from pc.exc
    except BaseException:
        if not io.cancelled:  # when cancelled, Robot.close sends the closing packets
            try:
                io.write(CLOSE_1, final=True)
            except Exception:
                pass
        raise


@dataclass
class _SyncState:
    """Counters across the whole SYNC phase (ARIA's NoPacketCount / TimeoutCount)."""

    attempts: int = 0
    """SYNC packets sent."""
    silent: int = 0
    """Consecutive SYNCs that got no packet at all."""
    swept: bool = False
    """The CLOSE-at-every-baud dislodge was done."""
    close_sent: bool = False
    """We sent CLOSE on this transport: if it closes now, it is the simulator ending the session."""
    reopens: int = 0
    dislodge_opens: int = 0
    recovered: int = 0
    echoes: int = 0
    """SYNC2 attempts that heard our own SYNC2 back."""
    restarts: int = 0
    """Restarts at SYNC0 after an unexpected reply (bounded by ``tries``)."""


def _handshake(
    io: LinkIO,
    model: str | None,
    preamble: bool | None,
    tries: int,
    sync_timeout_s: float,
    baud_sweep: bool,
    switch_baud: bool,
    config_timeout_s: float,
    open_timeout_s: float,
    reopen: Callable[[], Transport] | None,
    max_recoveries: int,
    dislodge: bool,
) -> HandshakeResult:
    clock = io.clock
    serial = io.transport.is_serial
    if preamble is None:
        preamble = serial
    st = _SyncState()
    if preamble:
        _write(io, PREAMBLE, "PREAMBLE")
        _drain(io, 0.2, "PREAMBLE", reopen, st)

    bauds = [io.transport.baud] if serial else [0]
    if serial and baud_sweep:
        bauds += [b for b in SWEEP_ORDER if b != bauds[0]]
    identity: Identity | None = None
    for bi, baud in enumerate(bauds):
        if bi > 0:
            log.info("no answer; trying %d baud", baud)
            io.set_baud(baud)
        try:
            identity = _sync(io, tries, sync_timeout_s, reopen, max_recoveries, st, dislodge)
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
            extra = ""
            if st.swept:
                extra += (
                    "; CLOSE was sent at 9600, 38400, 115200, 19200 and 57600 baud to end an "
                    "old connection"
                )
                if not baud_sweep:
                    extra += " (if a previous program switched the robot's baud, try baud_sweep)"
            if st.dislodge_opens:
                extra += "; OPEN was sent to dislodge a robot connected but not open"
            raise SyncError(
                na.stage,
                f"no answer to {na.stage} {at} after {tries} tries: {_HINT}{heard}{extra}",
            ) from None
    assert identity is not None
    recovered = st.recovered
    params, warning = choose_params(identity, model)
    log.info(
        "robot %r class %r subclass %r; using %s parameters",
        identity.name,
        identity.robot_class,
        identity.subclass,
        params.name,
    )

    # OPEN, then CONFIG (re-requested every 200 ms). A robot not yet open ignores CONFIG, and
    # one corrupted OPEN would leave it so: OPEN is re-sent every OPEN_RETRY_S until the first
    # SIP shows the robot open (a repeat to an open robot is harmless, it acts as a PULSE),
    # all within the same deadline.
    _write(io, OPEN_1, "OPEN")
    opens = 1
    early: list[Packet] = []
    config: Config | None = None
    t_open = clock.now()
    deadline = t_open + config_timeout_s
    next_req = t_open
    next_open = t_open + OPEN_RETRY_S
    while clock.now() < deadline and config is None:
        if not early and clock.now() >= next_open:
            _write(io, OPEN_1, "OPEN")
            opens += 1
            next_open = clock.now() + OPEN_RETRY_S
        if clock.now() >= next_req:
            _write(io, CONFIG_1, "CONFIG")
            next_req = clock.now() + 0.2
        pkts = _read(io, min(next_req, next_open if not early else deadline, deadline), "CONFIG")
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
            if clock.now() >= next_open:
                _write(io, OPEN_1, "OPEN")
                opens += 1
                next_open = clock.now() + OPEN_RETRY_S
            stop_at = min(first_deadline, next_open)
            early.extend(p for p in _read(io, stop_at, "OPEN") if p.type in SIP_TYPES)
        if not early:
            raise SyncError(
                "OPEN",
                f"robot answered SYNC2 ({identity.name!r}) but sent no SIP within "
                f"{max(open_timeout_s, config_timeout_s):.1f} s of OPEN (sent {opens} times)"
                + (f"; heard: {io.heard_hex()}" if io.heard else ""),
            )
    if opens > 1:
        log.info("OPEN sent %d times before the first SIP", opens)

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


class _PeerClosed(Exception):
    """The other end closed the link during ``stage`` (turned into a reopen or SyncError)."""

    def __init__(self, stage: str, exc: BaseException) -> None:
        super().__init__(stage)
        self.stage = stage
        self.exc = exc


def _write(io: LinkIO, data: bytes, stage: str) -> None:
    try:
        io.write(data)
    except LinkClosed as exc:
        raise _PeerClosed(stage, exc) from exc
    except TransportError as exc:
        raise SyncError(
            stage, f"{stage}: cannot write to {io.transport.description}: {exc}"
        ) from exc


def _read(io: LinkIO, deadline: float, stage: str) -> list[Packet]:
    try:
        left = deadline - io.clock.now()
        return io.read(max(0.0, min(left, 0.05))) if left > 0 else []
    except LinkClosed as exc:
        raise _PeerClosed(stage, exc) from exc
    except TransportError as exc:
        raise SyncError(stage, f"{stage}: {exc}") from exc


def _closed_error(io: LinkIO, pc: _PeerClosed, after_close: bool) -> SyncError:
    if after_close:
        return SyncError(
            pc.stage,
            f"the robot on {io.transport.description} closed the link on CLOSE "
            f"(MobileSim does this) during {pc.stage}; reconnect needed (no reopen given)",
        )
    if not io.bytes_in:
        return SyncError(
            pc.stage,
            f"link closed by the other end during {pc.stage} before a byte arrived from "
            f"{io.transport.description}: another client may be connected (the mock and "
            "MobileSim serve one client at a time), or the server refused the connection",
        )
    return SyncError(pc.stage, f"link closed by the other end during {pc.stage}: {pc.exc}")


def _reopen(
    io: LinkIO, reopen: Callable[[], Transport], stage: str, st: _SyncState, limit: int
) -> None:
    """MobileSim ended the session on our CLOSE: open a new link (a new session)."""
    st.reopens += 1
    if st.reopens > limit:
        raise SyncError(stage, f"the link to {io.transport.description} closed {st.reopens} times")
    log.info("link closed after CLOSE (simulator); reopening %s", io.transport.description)
    try:
        io.transport.close()
    except Exception:
        pass
    try:
        fresh = reopen()
    except TransportError as exc:
        raise SyncError(
            stage, f"{stage}: the robot closed the link; reopening failed: {exc}"
        ) from exc
    io.replace_transport(fresh)
    st.close_sent = False


def _drain(
    io: LinkIO,
    seconds: float,
    stage: str,
    reopen: Callable[[], Transport] | None,
    st: _SyncState,
    max_reopens: int = 4,
) -> int:
    """Discard input for ``seconds``; answer every SIP with CLOSE. Returns SIPs seen.

    A link closed by the other end after we sent CLOSE (MobileSim) is reopened with ``reopen``.
    """
    deadline = io.clock.now() + seconds
    sips = 0
    try:
        while io.clock.now() < deadline:
            for p in _read(io, deadline, stage):
                if p.type in SIP_TYPES:
                    sips += 1
                    if sips == 1 and stage == "PREAMBLE":
                        st.recovered += 1  # left open: found while draining, before SYNC0
                    if sips <= 5:
                        _write(io, CLOSE_1, stage)
                        st.close_sent = True
    except _PeerClosed as pc:
        if not st.close_sent or reopen is None:
            raise _closed_error(io, pc, st.close_sent) from None
        _reopen(io, reopen, stage, st, max_reopens)
    return sips


DISLODGE_BAUDS = (9600, 38400, 115200, 19200, 57600)
"""ARIA's order for the CLOSE-at-every-baud dislodge (§2.3 step 2)."""


def _pause(io: LinkIO, seconds: float, stage: str) -> None:
    """Let ``seconds`` pass while discarding input (works on real and simulated clocks)."""
    deadline = io.clock.now() + seconds
    while io.clock.now() < deadline:
        _read(io, deadline, stage)


def _close_sweep(io: LinkIO, stage: str) -> None:
    """CLOSE int 1 at every Pioneer baud (3 ms + the packet's air time apart), then back."""
    orig = io.transport.baud
    log.info("no answer to %s: sending CLOSE at every baud to end a possible old connection", stage)
    for b in DISLODGE_BAUDS:
        io.set_baud(b)
        _write(io, CLOSE_1, stage)
        _pause(io, len(CLOSE_1) * 10.0 / b + 0.003, stage)
    io.set_baud(orig)


def _sync(
    io: LinkIO,
    tries: int,
    timeout_s: float,
    reopen: Callable[[], Transport] | None,
    max_recoveries: int,
    st: _SyncState,
    dislodge: bool,
) -> Identity:
    clock = io.clock
    k = 0
    misses = 0
    io.heard.clear()
    while True:
        stage = f"SYNC{k}"
        try:
            _write(io, SYNC[k], stage)
            st.attempts += 1
            deadline = clock.now() + timeout_s
            reply: Packet | None = None
            echoed = False
            while reply is None and clock.now() < deadline:
                pkts = _read(io, deadline, stage)
                # Ignore late duplicate echoes of earlier stages (a retried SYNC answered twice).
                pkts = [p for p in pkts if not (p.type < k and not p.payload)]
                if k == 2:
                    # SYNC0/1 echoes look like the robot's, but the robot answers SYNC2 with its
                    # identity: an empty type 2 is our own packet coming back.
                    mine = [p for p in pkts if p.type == 2 and not p.payload]
                    if mine:
                        echoed = True
                        pkts = [p for p in pkts if p not in mine]
                if pkts:
                    # A sync echo or identity is what we wait for; otherwise the first packet.
                    want = [p for p in pkts if p.type == k]
                    reply = want[0] if want else pkts[0]
            if reply is None and echoed:
                st.echoes += 1
                if st.echoes >= ECHOES_TO_GIVE_UP:
                    raise SyncError(
                        stage,
                        f"{ECHO_MESSAGE}: {io.transport.description} sent our SYNC packets "
                        f"back unchanged and no robot answered SYNC2 ({st.echoes} tries); "
                        "is it a loopback plug, or a radio modem in echo mode?",
                    )
            if reply is None:
                misses += 1
                st.silent += 1
                if misses >= tries:
                    raise _NoAnswer(stage, io.heard_hex())
                if not dislodge:
                    continue
                if io.transport.is_serial and st.silent == 2 and st.attempts == 2 and not st.swept:
                    st.swept = True
                    _close_sweep(io, stage)
                    st.close_sent = True
                if st.silent > 3:
                    log.info("no answer to %s: sending OPEN to dislodge the robot", stage)
                    _write(io, OPEN_1, stage)
                    st.dislodge_opens += 1
                continue
            st.silent = 0
            if reply.type == k and (k < 2 or reply.payload):
                if k == 2:
                    ident = decode_identity(reply)
                    if ident.problem:
                        log.warning("SYNC2 reply: %s (%s)", ident.problem, hexdump(reply.payload))
                    return ident
                k += 1
                misses = 0
                continue
            if reply.type in SIP_TYPES:
                st.recovered += 1
                if st.recovered > max_recoveries:
                    raise SyncError(
                        stage,
                        f"robot keeps streaming SIPs (type 0x{reply.type:02X}) after "
                        f"{max_recoveries} CLOSE attempts: another program may be connected to it",
                    )
                log.warning(
                    "robot was left open (SIP 0x%02X in reply to %s): closing and resynchronising",
                    reply.type,
                    stage,
                )
                _write(io, CLOSE_1, stage)
                st.close_sent = True
                _drain(io, 0.2, stage, reopen, st)
                k, misses = 0, 0
                continue
            # Unexpected type (0xFF reset notice, stale CONFIG, echo of another stage): start over.
            log.info("unexpected reply 0x%02X to %s; restarting at SYNC0", reply.type, stage)
            _drain(io, 0.2, stage, reopen, st)
            misses += 1
            st.restarts += 1  # misses restart with every good echo: this one does not
            if misses >= tries or st.restarts > 2 * tries:
                raise SyncError(
                    stage,
                    f"no valid answer to {stage} after {tries} tries "
                    f"(last reply type 0x{reply.type:02X}"
                    f"); heard: {io.heard_hex()}",
                )
            k = 0
        except _PeerClosed as pc:
            # After our CLOSE a simulator ends the TCP session: open a new one, start again.
            if not st.close_sent or reopen is None:
                raise _closed_error(io, pc, st.close_sent) from None
            _reopen(io, reopen, pc.stage, st, max_recoveries + 1)
            k, misses = 0, 0
            io.heard.clear()


def _switch_baud(io: LinkIO, old: int, new: int, early: list[Packet]) -> int:
    """HOSTBAUD switch (ARIA §2.3 step 5); returns the baud in use afterwards."""
    clock = io.clock
    early.extend(io.read_until(clock.now() + 0.01))
    _write(io, encode_command(Cmd.HOSTBAUD, BAUD_CODES[new]), "HOSTBAUD")
    io.read_until(clock.now() + 0.01)
    io.set_baud(new)
    io.read_until(clock.now() + 0.01)
    _write(io, PULSE, "HOSTBAUD")
    deadline = clock.now() + 0.9
    while clock.now() < deadline:
        pkts = _read(io, deadline, "HOSTBAUD")
        if pkts:
            early.extend(p for p in pkts if p.type in SIP_TYPES)
            log.info("switched host baud %d -> %d", old, new)
            return new
    log.warning("no packet at %d baud after HOSTBAUD; staying at %d", new, old)
    io.set_baud(old)
    return old

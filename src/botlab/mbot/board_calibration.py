"""A calibration written to a botlab board's FRAM (``botlab calibrate
--to-board``): the BOTLAB_CALIBRATION payload of a fitted calibration (topic
241, core's mbot_board.h), and the exchange that sends it and waits for the
board's BOTLAB_STATUS to say it took it.  docs/mbot.md, "botlab's board
topics".

The board validates the calibration as its firmware config would
(botlab_firmware_validate), re-initialises its firmware with it and writes
botlab's FRAM block on its next pass; its status counts each outcome
(calibrations_accepted, calibrations_refused, persist_failures), so the host
reads the outcome as which counter grew past the status before the send."""

from __future__ import annotations

import time
from typing import TYPE_CHECKING, Any, Mapping

from botlab.mbot.board_status import calibration_source_name, refusal_name

if TYPE_CHECKING:
    from botlab.calibration.store import Calibration
    from botlab.mbot.link import Link
    from botlab.robot.profile import RobotProfile

#: How long (wall time) the host waits for the board's answer, at most: the
#: status comes at 10 Hz (status_every_passes 22 at 220 Hz), so 3 s is a
#: board that is not answering, not a slow one.
WRITE_TIMEOUT_S = 3.0
#: Each wait for frames within it (the link's TIMESYNC goes on meanwhile).
POLL_S = 0.05


def self_calibration(profile: "RobotProfile", seed: int = 1, meta: dict[str, Any] | None = None) -> "Calibration":
    """The calibration a served board carries by default (`botlab serve`, with
    or without --firmware): `botlab calibrate`'s procedure on the board's own
    plant at its main loop's rate, as a stock MBot was calibrated once."""
    from botlab.experiments.calibrate.run import run_calibration
    from botlab.robot.profile import board_profile
    from botlab.sim.robot import sim_robot_factory

    board = board_profile(profile)
    return run_calibration(sim_robot_factory(board), board, seed=seed, meta=meta).calibration


def wheel_gains(calibration: "Calibration", profile: "RobotProfile") -> tuple[Any, Any, str]:
    """The wheel loops' gains the board gets: the calibration's (tuned) if it
    has any, else the profile's preset, as botlab.robot.config.drive_config
    resolves them for the host's firmware; with where they came from."""
    from botlab.core.drive import preset_gains

    if calibration.gains is not None:
        return calibration.gains.left_wheel, calibration.gains.right_wheel, "calibration"
    gains = preset_gains(profile.control.gains_preset)
    return gains.left_wheel, gains.right_wheel, f"preset {profile.control.gains_preset}"


def calibration_payload(calibration: "Calibration", profile: "RobotProfile") -> dict[str, Any]:
    """The BOTLAB_CALIBRATION dict (botlab._core.mbot_calibration_pack's keys)
    of a calibration: its lines in botlab's units (slope in duty per m/s of
    the rim, intercept a duty), its polarities and the wheel loops' kp, ki,
    kd (wheel_gains)."""
    left_gains, right_gains, _ = wheel_gains(calibration, profile)

    def line(side: str, direction: str) -> dict[str, float]:
        fit = calibration.lines[side][direction]
        return {"slope": float(fit.slope), "intercept": float(fit.intercept)}

    def pid(loop: Any) -> dict[str, float]:
        return {"kp": float(loop.kp), "ki": float(loop.ki), "kd": float(loop.kd)}

    polarity = calibration.polarity
    return {
        "left": {"forward": line("left", "forward"), "reverse": line("left", "reverse")},
        "right": {"forward": line("right", "forward"), "reverse": line("right", "reverse")},
        "polarity": {"left_encoder": int(polarity.left_encoder), "right_encoder": int(polarity.right_encoder),
                     "left_motor": int(polarity.left_motor), "right_motor": int(polarity.right_motor)},
        "gains": {"left": pid(left_gains), "right": pid(right_gains)},
    }


def _grew(now: Mapping[str, Any], before: Mapping[str, Any], key: str) -> bool:
    """Whether a status counter moved since before (a board that restarted
    meanwhile starts its counters again: any other value is a change too)."""
    return int(now[key]) != int(before[key])


def _newer(status: Mapping[str, Any] | None, than: Mapping[str, Any] | None) -> bool:
    return status is not None and status is not than


def _receive_status(link: "Link", deadline_s: float, after: Mapping[str, Any] | None) -> dict[str, Any] | None:
    """The link pumped until a BOTLAB_STATUS other than ``after`` arrives
    (Link keeps the last in board_status), or None at the deadline."""
    while True:
        if _newer(link.board_status, after):
            return link.board_status
        left_s = deadline_s - time.monotonic()
        if left_s <= 0.0:
            return None
        link.receive(min(POLL_S, left_s))


def write_to_board(link: "Link", payload: Mapping[str, Any], timeout_s: float = WRITE_TIMEOUT_S) -> dict[str, Any]:
    """Sends the calibration and waits (timeout_s of wall time in all) for the
    board's status to answer it.  The result: ``accepted`` (and persisted),
    ``outcome`` ("accepted", "refused", "persist-failed", "no-answer",
    "no-status"), ``message`` (what to tell the user) and, from the board's
    last status, ``calibration_source`` and the counters.

    A board that has said nothing of botlab yet is given until the deadline
    for a first status, the baseline the answer is judged against, before
    the calibration goes: a stock board never sends one ("no-status")."""
    deadline_s = time.monotonic() + timeout_s
    before = link.board_status or _receive_status(link, deadline_s, None)
    if before is None:
        return {"accepted": False, "outcome": "no-status",
                "message": f"the board on {link.name} does not run botlab's firmware (no BOTLAB_STATUS)"}
    link.send("BOTLAB_CALIBRATION", dict(payload))
    accepted_by: dict[str, Any] | None = None
    status = before
    while True:
        newer = _receive_status(link, deadline_s, status)
        if newer is None:
            break
        status = newer
        if _grew(status, before, "calibrations_refused"):
            why = refusal_name(status["last_refusal"])
            return _result(False, "refused", status,
                           f"the board on {link.name} refused the calibration (last refusal: {why}): "
                           f"its firmware's checks found it unusable")
        if _grew(status, before, "persist_failures"):
            return _result(False, "persist-failed", status,
                           f"the board on {link.name} took the calibration but could not write it to its FRAM "
                           f"(persist_failures {status['persist_failures']}): it holds it until it restarts")
        if accepted_by is None and _grew(status, before, "calibrations_accepted"):
            accepted_by = status
        elif accepted_by is not None:
            # a status after the accepting one: the FRAM write (the pass after
            # the accept) has reported by now, and did not fail
            break
    if accepted_by is not None:
        return _result(True, "accepted", status, f"the board on {link.name} took the calibration "
                                                 f"(calibration source {calibration_source_name(status['calibration_source'])})")
    return _result(False, "no-answer", status,
                   f"the board on {link.name} did not answer the calibration within {timeout_s:g} s "
                   f"(its BOTLAB_STATUS counted no calibration)")


def _result(accepted: bool, outcome: str, status: Mapping[str, Any], message: str) -> dict[str, Any]:
    return {"accepted": accepted, "outcome": outcome, "message": message,
            "calibration_source": calibration_source_name(status["calibration_source"]),
            "calibrations_accepted": int(status["calibrations_accepted"]),
            "calibrations_refused": int(status["calibrations_refused"]),
            "persist_failures": int(status["persist_failures"]),
            "last_refusal": refusal_name(status["last_refusal"])}

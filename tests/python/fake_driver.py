#!/usr/bin/env python3
"""A tiny fake gripper driver: the swap point of docs/executor.md, proved in the tests.

It answers QG_EXECUTE_REQUEST like a real driver would (through qgorch.driver.ExecutorServer:
heartbeats with role "driver", QUEUED, the phases, arm states, a snapshot, one trial_result),
but moves nothing: each phase takes `--phase-s` seconds of wall time, the arm state is a fixed
pose, the picture is a flat card with the phase written on it, and the numbers are a scripted
outcome, not physics: held when the request's grip force limit is at least the object's
weight / (2 mu) (the two-pad Coulomb bound; 0 = the driver's maximum of 50 N), and
max_torque_sustained_nm = mu * grip * 0.01 m (a 10 mm contact radius). It refuses what a real
driver must refuse: non-finite or non-unit poses, an opening over its 0.15 m stroke.

usage: fake_driver.py [--instance-id ID] [--queue N] [--phase-s S] [--time-scale F]
                      [--heartbeat-period S]
Run it inside scripts/privbus; SIGTERM/SIGINT stop it (exit 0).
"""
import argparse
import io
import math
import os
import signal
import sys
import threading

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "..", "..", "orchestrator"))

import quadgrasp  # noqa: E402
from qgorch.driver import ExecutorServer, TrialRefused  # noqa: E402

S = quadgrasp.status
STROKE_M = 0.15
MAX_GRIP_N = 50.0


def card(text, width, height):
    """A PNG: a light card with a dark bar whose length is the progress, and the text."""
    from PIL import Image, ImageDraw
    img = Image.new("RGB", (width, height), (235, 235, 230))
    d = ImageDraw.Draw(img)
    d.text((8, height // 2 - 6), text, fill=(20, 20, 20))
    buf = io.BytesIO()
    img.save(buf, format="PNG")
    return buf.getvalue()


class FakeDriver(ExecutorServer):
    role = "driver"

    def __init__(self, phase_s, time_scale, **kw):
        super().__init__(**kw)
        self.phase_s = phase_s
        self.time_scale = time_scale

    def run_trial(self, req, report):
        c = req.candidate
        for name, v in (("candidate.position_m", c.position_m), ("candidate.quaternion", c.quaternion),
                        ("placement_position_m", req.placement_position_m)):
            if not all(math.isfinite(x) for x in v):
                raise TrialRefused(S.ERROR_BAD_REQUEST, f"{name} is not finite (NaN or Inf)")
        if abs(math.sqrt(sum(x * x for x in c.quaternion)) - 1) > 1e-3:
            raise TrialRefused(S.ERROR_BAD_REQUEST, "candidate.quaternion must be a unit quaternion")
        if not (0 < c.opening_m <= STROKE_M):
            raise TrialRefused(S.ERROR_BAD_REQUEST, f"candidate.opening_m {c.opening_m} m is wider than "
                               f"the gripper's stroke ({STROKE_M} m)")
        mu = req.friction or 0.5
        grip = req.grip_force_n or MAX_GRIP_N
        mass = req.mass_kg or 0.1
        w, h = req.snapshot_width or 160, req.snapshot_height or 120
        for phase in ("PLANNING_PATH", "PRE_GRASP", "APPROACH", "CLOSE", "LIFT", "HOLD", "DISTURB"):
            if report.cancelled:
                return {"message": "stopped", "held": False}
            report.phase(phase, f"fake {phase.lower()}")
            if req.snapshot_flags & (1 << quadgrasp.execute_status.__dict__[phase]):
                report.snapshot(phase, card(f"fake driver: {phase}", w, h), w, h, caption=f"fake {phase}")
            report.arm_state(q=[0.0, 0.5, 0.0, 1.0, 0.0, 0.5, 0.0], fingers=(0.01, 0.01),
                             forces=(grip, grip) if phase in ("LIFT", "HOLD", "DISTURB") else (0.0, 0.0))
            # HOLD lasts the request's hold time at the fake's time scale (0 = 1 s).
            wait = (req.hold_time_s or 1.0) * self.time_scale if phase == "HOLD" else self.phase_s
            threading.Event().wait(wait)
        held = 2 * mu * grip >= mass * 9.81
        return {"held": held, "dropped": not held, "grip_force_n": grip, "contact_count": 2,
                "max_torque_sustained_nm": mu * grip * 0.01 if held else 0.0,
                "failure_reason": 0 if held else quadgrasp.trial_result.REASON_DROPPED_LIFT,
                "failure_message": "" if held else "scripted: the grip cannot carry the weight",
                "message": f"fake trial: {'held' if held else 'dropped'} (no physics)"}


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--instance-id", default=None)
    ap.add_argument("--queue", type=int, default=4)
    ap.add_argument("--phase-s", type=float, default=0.02)
    ap.add_argument("--time-scale", type=float, default=0.05,
                    help="wall seconds per second of the request's hold time")
    ap.add_argument("--heartbeat-period", type=float, default=1.0)
    a = ap.parse_args()
    stop = threading.Event()
    signal.signal(signal.SIGTERM, lambda *_: stop.set())
    signal.signal(signal.SIGINT, lambda *_: stop.set())
    try:
        d = FakeDriver(a.phase_s, a.time_scale, instance_id=a.instance_id, queue=a.queue,
                       heartbeat_period=a.heartbeat_period)
    except (RuntimeError, ValueError) as e:
        sys.exit(f"fake_driver.py: {e}")
    print(f"[{d.instance_id}] up", flush=True)
    d.serve(stop)
    print(f"[{d.instance_id}] down", flush=True)


if __name__ == "__main__":
    main()

"""Start, watch, restart and stop the bus processes of a run: the planner daemon, the simulator
and lcm-logger (docs/orchestrator.md).

A process counts as dead when it exits, and as hung when its heartbeat is older than 3 periods
(a heartbeat is the only sign of life the bus gives); either way restart() kills what is left
and starts it again with a new log file. stop() stops everything (SIGTERM, then SIGKILL).
"""
from __future__ import annotations

import ctypes
import os
import signal
import subprocess
import sys
import time

from . import paths

_PR_SET_PDEATHSIG = 1


def _die_with(parent):
    """For the child before exec (Linux): SIGTERM when the process that started it goes, also
    when it is killed with SIGKILL, so that a run's planner, simulator and logger never outlive
    the orchestrator. (The signal follows the starting thread: the supervisor starts its
    processes from the main thread only.) A parent gone before the call: exit at once."""
    def preexec():
        if sys.platform.startswith("linux"):
            libc = ctypes.CDLL(None, use_errno=True)
            libc.prctl(_PR_SET_PDEATHSIG, signal.SIGTERM, 0, 0, 0)
            if os.getppid() != parent:
                os._exit(1)
    return preexec


class Managed:
    def __init__(self, role, instance_id, argv, log_dir, part=1):
        self.role = role
        self.instance_id = instance_id
        self.argv = argv
        self.log_dir = log_dir
        self.part = part  # the run's part (1, then one more per --resume): its own log files
        self.proc = None
        self.starts = 0
        self.log_path = ""

    def start(self):
        self.starts += 1
        suffix = ("" if self.part == 1 else f".p{self.part}") + ("" if self.starts == 1 else f".{self.starts}")
        self.log_path = os.path.join(self.log_dir, f"{self.role}{suffix}.log")
        log = open(self.log_path, "w")
        self.proc = subprocess.Popen(self.argv, stdout=log, stderr=subprocess.STDOUT,
                                     start_new_session=True,  # Ctrl-C reaches us, not them
                                     preexec_fn=_die_with(os.getpid()))
        log.close()
        self.started = time.monotonic()

    def alive(self):
        return self.proc is not None and self.proc.poll() is None

    def stop(self, timeout=15.0):
        if not self.alive():
            return self.proc.returncode if self.proc else None
        self.proc.send_signal(signal.SIGTERM if self.role != "logger" else signal.SIGINT)
        try:
            return self.proc.wait(timeout)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            return self.proc.wait()


class Supervisor:
    """The run's own processes on the current bus (the caller is inside the private bus, or
    passes lcm_url for a bus of the operator's choice)."""

    def __init__(self, run_dir, model_roots, lcm_url=None, with_planner=True, with_sim=True,
                 with_logger=True, sim_argv=None, allow_network=False, tag=None, part=1):
        self.log_dir = os.path.join(run_dir, "logs")
        os.makedirs(self.log_dir, exist_ok=True)
        tag = tag or f"{os.getpid()}"
        self.procs = {}
        extra = (["--lcm-url", lcm_url] if lcm_url else []) + (["--allow-network"] if allow_network else [])
        roots = [a for r in model_roots for a in ("--model-root", r)]
        self.bus_log = os.path.join(run_dir, "bus.lcmlog" if part == 1 else f"bus.{part}.lcmlog")
        if with_logger:
            argv = ["lcm-logger", "-q", "-f", self.bus_log]
            if lcm_url:
                argv += ["--lcm-url", lcm_url]
            self.procs["logger"] = Managed("logger", "", argv, self.log_dir, part)
        if with_planner:
            iid = f"qg-planner-{tag}"
            self.procs["planner"] = Managed("planner", iid, [paths.planner_exe(), "--instance-id", iid,
                                                             "--heartbeat-period", "0.5", *roots, *extra],
                                            self.log_dir, part)
        if with_sim:
            iid = f"qg-sim-{tag}"
            argv = sim_argv or [paths.sim_exe(), "--heartbeat-period", "0.5", *roots, *extra]
            self.procs["sim"] = Managed("sim", iid, [*argv, "--instance-id", iid], self.log_dir, part)
        self.events = []  # (time, role, what)

    def instance(self, role):
        p = self.procs.get(role)
        return p.instance_id if p else None

    def start(self):
        for p in self.procs.values():
            p.start()
        if "logger" in self.procs:
            time.sleep(0.3)  # let the logger subscribe before the first request

    def wait_ready(self, client, timeout=30.0):
        """Wait for the heartbeats of the planner and the simulator."""
        if "planner" in self.procs:
            client.wait_for_planner(timeout=timeout, instance_id=self.procs["planner"].instance_id)
        if "sim" in self.procs:
            client.wait_for_executor(timeout=timeout, instance_id=self.procs["sim"].instance_id)

    def problem(self, role, client):
        """Why `role` needs a restart ("" when it is fine): exited, or heartbeat too old."""
        p = self.procs.get(role)
        if p is None:
            return ""
        if not p.alive():
            return f"{role} exited with status {p.proc.returncode}"
        if role == "logger":
            return ""
        hb = client.heartbeats.get(p.instance_id)
        now = time.monotonic()
        if hb is None:
            return "" if now - p.started < 30 else f"{role} sent no heartbeat in 30 s"
        t, beat = hb
        if now - t > 3 * max(beat.period_s, 0.05) + 1.0:
            return f"{role} is hung: no heartbeat for {now - t:.1f} s"
        return ""

    def restart(self, role, client, why):
        p = self.procs[role]
        self.events.append((time.time(), role, f"restarted: {why}"))
        if p.alive():
            p.proc.kill()
            p.proc.wait()
        with client._lock:  # forget the dead instance's heartbeats
            client.heartbeats.pop(p.instance_id, None)
        p.start()
        if role == "planner":
            client.wait_for_planner(timeout=30, instance_id=p.instance_id)
        elif role == "sim":
            client.wait_for_executor(timeout=30, instance_id=p.instance_id)

    def stop(self):
        codes = {}
        for role in ("planner", "sim", "logger"):
            if role in self.procs:
                codes[role] = self.procs[role].stop()
        return codes

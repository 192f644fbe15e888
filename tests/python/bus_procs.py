"""Processes for the bus tests (test_planner_bus, test_sim_bus, test_executor_contract): the
private-bus guard, the executables CTest names, and a daemon process with its log in a file."""
import os
import signal
import subprocess
import tempfile

import pytest
import qgbus

REPO = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
MODELS = os.path.join(REPO, "models")


def require_privbus(test_file):
    """Fail (not skip) outside a private bus: these tests use UDP multicast."""
    if not qgbus.in_private_bus():
        pytest.fail("these tests use UDP multicast and must run inside scripts/privbus "
                    f"(scripts/privbus .venv/bin/python -m pytest tests/python/{test_file})")


def exe(var, what):
    """The executable CTest passes in environment variable `var`."""
    p = os.environ.get(var, "")
    if not os.access(p, os.X_OK):
        pytest.fail(f"{var}={p!r} is not an executable {what}: build the project (CTest sets it)")
    return p


def planner_exe():
    return exe("QG_PLANNER", "(quadgrasp_planner)")


def sim_exe():
    return exe("QG_SIM", "(quadgrasp_sim)")


class Daemon:
    """A process (a planner, a simulator, a driver) with its output in a log file."""

    def __init__(self, args, instance_id):
        self.instance_id = instance_id
        self.log = tempfile.NamedTemporaryFile("w+", prefix=f"{instance_id}-", suffix=".log", delete=False)
        self.args = list(args)
        self.proc = subprocess.Popen(self.args, stdout=self.log, stderr=subprocess.STDOUT)

    @classmethod
    def of(cls, program, instance_id, *args):
        """A quadgrasp daemon: `program --instance-id ID --model-root models ARGS`."""
        return cls([program, "--instance-id", instance_id, "--model-root", MODELS, *args], instance_id)

    def alive(self):
        return self.proc.poll() is None

    def text(self):
        with open(self.log.name) as f:
            return f.read()

    def stop(self, sig=signal.SIGTERM, timeout=15):
        """Send `sig` and wait; a process that does not stop is killed and the test fails."""
        if self.alive():
            self.proc.send_signal(sig)
        try:
            return self.proc.wait(timeout)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()
            raise AssertionError(f"{self.instance_id} did not stop within {timeout} s after {sig}:\n{self.text()}")

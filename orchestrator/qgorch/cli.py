"""The `quadgrasp` command (DESIGN.md section 5, docs/orchestrator.md).

  quadgrasp demo [--out DIR]                     the bundled trial script on the nine objects
  quadgrasp trial FILE.yaml [--out DIR] [--run DIR] [--resume]
  quadgrasp plan MESH [--units U] [--scale S] [--up file|x|y|z] [--out DIR]
  quadgrasp up | down | status                    processes on a bus that outlives the command
  quadgrasp report RUN_DIR

Without --lcm-url the command brings up a private bus of its own (scripts/privbus: a network
namespace with only loopback) with a planner daemon and a simulator, supervises them and tears
them down at the end, Ctrl-C included. With --lcm-url it joins that bus and starts nothing
unless --start is given (then it starts its own planner and simulator there).
"""
from __future__ import annotations

import argparse
import datetime
import json
import os
import signal
import subprocess
import sys
import time

from . import paths

EXIT_OK, EXIT_FAIL, EXIT_USAGE, EXIT_SETUP = 0, 1, 2, 3


def _die(msg, code=EXIT_USAGE):
    print(f"quadgrasp: {msg}", file=sys.stderr)
    sys.exit(code)


def _inside_private_bus():
    import qgbus
    return qgbus.in_private_bus()


def _reexec_in_private_bus(argv):
    """Run this same command inside a new private bus (scripts/privbus --new)."""
    pb = paths.privbus()
    cmd = [pb, "--new", "--", sys.executable, "-m", "qgorch.cli", *argv]
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([os.path.join(paths.REPO, "orchestrator"),
                                         os.path.join(paths.build_dir(), "lcmtypes", "python"),
                                         env.get("PYTHONPATH", "")]).rstrip(os.pathsep)
    env["QG_ORCH_IN_PRIVBUS"] = "1"
    # Ctrl-C goes to the whole foreground group; the inner command handles it.
    signal.signal(signal.SIGINT, lambda *_: None)  # not SIG_IGN: that would be inherited
    rc = subprocess.call(cmd, env=env)
    # A signal, as the shell reports it (128 + N) or as Python does (-N): say which, and exit
    # 128 + N (not sys.exit(-9), which the shell sees as 247).
    sig = -rc if rc < 0 else (rc - 128 if 128 < rc < 160 else 0)
    if sig:
        try:
            name = signal.Signals(sig).name
        except ValueError:
            name = f"signal {sig}"
        print(f"quadgrasp: the run's process ended by {name} (signal {sig}); the trials finished so far "
              f"are in its results.jsonl (continue with --resume)", file=sys.stderr)
        sys.exit(128 + sig)
    sys.exit(rc if rc != 125 else EXIT_SETUP)


def _join_up(args, raw_argv):
    """Re-execute this command inside the network namespace of the bus `quadgrasp up` made."""
    sp = _state_path(args)
    if not os.path.exists(sp):
        _die(f"--join: nothing is up ({sp} does not exist): run `quadgrasp up` first", EXIT_FAIL)
    st = json.load(open(sp))
    if not _pid_alive(st.get("pid", -1)):
        _die(f"--join: the serve process {st.get('pid')} is gone; `quadgrasp down` clears the state", EXIT_FAIL)
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([os.path.join(paths.REPO, "orchestrator"),
                                         os.path.join(paths.build_dir(), "lcmtypes", "python"),
                                         env.get("PYTHONPATH", "")]).rstrip(os.pathsep)
    env.update(st.get("env", {}))
    env["QG_ORCH_JOINED"] = "1"
    signal.signal(signal.SIGINT, lambda *_: None)  # not SIG_IGN: that would be inherited
    sys.exit(subprocess.call(["nsenter", f"--net=/proc/{st['pid']}/ns/net", "--", sys.executable, "-m",
                              "qgorch.cli", *raw_argv], env=env))


def _bus_context(args, raw_argv):
    """(lcm_url or None, own_processes). Re-executes inside a private bus when needed."""
    if getattr(args, "join", False):
        if os.environ.get("QG_ORCH_JOINED") != "1":
            _join_up(args, raw_argv)
        return None, False  # the processes `up` started serve this run
    if args.lcm_url:
        return args.lcm_url, bool(args.start)
    if not _inside_private_bus():
        if os.environ.get("QG_ORCH_IN_PRIVBUS") == "1":
            _die("the private bus did not come up (scripts/privbus)", EXIT_SETUP)
        _reexec_in_private_bus(raw_argv)
    return None, True


def _run_dir(out, name, run=None):
    if run:
        return os.path.abspath(run)
    stamp = datetime.datetime.now(datetime.timezone.utc).strftime("%Y%m%dT%H%M%SZ")
    return os.path.abspath(os.path.join(out, f"{name}-{stamp}"))


def _latest_run(out, name):
    if not os.path.isdir(out):
        return None
    runs = sorted(d for d in os.listdir(out) if d.startswith(name + "-") and
                  os.path.isfile(os.path.join(out, d, "results.jsonl")))
    return os.path.join(out, runs[-1]) if runs else None


def cmd_trial(args, raw_argv, script_path=None, only=None):
    from .script import ScriptError, load_script
    path = script_path or args.file
    try:
        script = load_script(path)
    except ScriptError as e:
        _die(str(e))
    if only:
        names = [o.name for o in script.objects]
        unknown = [n for n in only if n not in names]
        if unknown:
            _die(f"--objects: {', '.join(unknown)} not in the script (its objects: {', '.join(names)})")
        script.objects = [o for o in script.objects if o.name in only]
    url, own = _bus_context(args, raw_argv)
    from . import runner as rn
    from .client import PlannerClient
    from .supervisor import Supervisor

    out = os.path.abspath(args.out)
    if args.resume and not args.run:
        run_dir = _latest_run(out, script.name)
        if run_dir is None:
            _die(f"--resume: no earlier run of {script.name!r} in {out}")
    else:
        run_dir = _run_dir(out, script.name, args.run)
    if os.path.exists(os.path.join(run_dir, "results.jsonl")) and not args.resume:
        _die(f"{run_dir} already holds a run: pass --resume to continue it, or another --run")
    os.makedirs(run_dir, exist_ok=True)
    if not os.path.exists(os.path.join(run_dir, "script.yaml")):
        rn.write_atomic(os.path.join(run_dir, "script.yaml"), script.text.encode())
    roots = sorted({paths.models_dir()} | {os.path.dirname(o.mesh_path) for o in script.objects if not o.bundled})
    sim_argv = None
    if args.executor:
        sim_argv = args.executor.split()
    # run.json keeps every part of the run: the first start and each --resume (its start,
    # command, events, interruption), each part with its own logs and bus log.
    meta_path = os.path.join(run_dir, "run.json")
    earlier = None
    if args.resume and os.path.exists(meta_path):
        try:
            earlier = json.load(open(meta_path))
        except (OSError, ValueError):
            earlier = None  # unreadable: kept aside below, not overwritten
            os.replace(meta_path, meta_path + f".unreadable-{int(time.time())}")
    parts = list(earlier.get("parts") or [{k: earlier.get(k) for k in (
        "started", "finished", "command", "bus", "interrupted", "processes", "events") if k in earlier}]) \
        if earlier else []
    part_no = len(parts) + 1
    sup = None
    if own:
        sup = Supervisor(run_dir, roots, lcm_url=url, sim_argv=sim_argv, allow_network=bool(url),
                         with_logger=True, part=part_no)
    now = rn.utc_now()
    part = {"part": part_no, "started": now, "command": ["quadgrasp", *raw_argv],
            "bus": url or "private (scripts/privbus)", "bus_log": os.path.basename(sup.bus_log) if sup else None}
    meta = {"name": script.name, "script": script.path, "started": (earlier or {}).get("started", now),
            "command": (earlier or {}).get("command", ["quadgrasp", *raw_argv]),
            "bus": part["bus"], "run_dir": run_dir, "resumed": part_no > 1, "parts": parts + [part],
            "events": list((earlier or {}).get("events", []))}
    rn.write_atomic(meta_path, json.dumps(meta, indent=2).encode())
    interrupted = False
    client = None
    try:
        if sup:
            sup.start()
        client = PlannerClient(lcm_url=url or None, sender=f"quadgrasp-{os.getpid()}", resend_s=1.0)
        if sup:
            sup.wait_ready(client)
            meta["processes"] = {r: {"instance_id": p.instance_id, "argv": p.argv} for r, p in sup.procs.items()}
            part["processes"] = meta["processes"]
            rn.write_atomic(meta_path, json.dumps(meta, indent=2).encode())  # known now, also if killed
        else:
            client.wait_for_planner(timeout=20)
            client.wait_for_executor(timeout=20)
        print(f"run {script.name}: {len(list(script.trials()))} trials of {len(script.objects)} objects -> {run_dir}",
              flush=True)
        r = rn.Runner(script, client, run_dir, supervisor=sup, use_uri=own, resume=args.resume, quiet=args.quiet)
        r.run()
    except KeyboardInterrupt:
        interrupted = True
        print("\ninterrupted: the trials finished so far are in results.jsonl; continue with --resume",
              file=sys.stderr)
    except paths.SetupError as e:
        _die(str(e), EXIT_SETUP)
    finally:
        if client:
            client.close()
        if sup:
            events = [{"time": t, "role": ro, "what": w, "part": part_no} for t, ro, w in sup.events]
            part["events"] = events
            meta["events"] = meta["events"] + events
            sup.stop()
        if meta.get("processes"):
            part["processes"] = meta["processes"]
        part["finished"] = meta["finished"] = rn.utc_now()
        part["interrupted"] = meta["interrupted"] = interrupted
        rn.write_atomic(meta_path, json.dumps(meta, indent=2).encode())
    return _finish_report(run_dir, interrupted)


def _finish_report(run_dir, interrupted=False):
    from . import report
    try:
        report.write_report(run_dir)
        run = report.load_run(run_dir)
        print(report.summary_table(run))
    except Exception as e:  # noqa: BLE001 - the results are safe; say why there is no report
        print(f"quadgrasp: the report could not be written: {e}", file=sys.stderr)
        return EXIT_FAIL
    print(f"report: {os.path.join(run_dir, 'report.html')}")
    return EXIT_FAIL if interrupted else EXIT_OK


def cmd_demo(args, raw_argv):
    here = os.path.join(os.path.dirname(__file__), "data", "demo.yaml")
    only = [x for x in (args.objects or "").split(",") if x]
    return cmd_trial(args, raw_argv, script_path=here, only=only)


def cmd_report(args, raw_argv):
    if not os.path.isfile(os.path.join(args.run_dir, "results.jsonl")):
        _die(f"{args.run_dir} is not a run folder (no results.jsonl)")
    return _finish_report(os.path.abspath(args.run_dir))


def cmd_plan(args, raw_argv):
    from .script import _manifest, bundled_by_path
    try:
        man = _manifest()
    except (OSError, ValueError) as e:
        _die(f"the bundled manifests cannot be read: {e}")
    mesh = os.path.abspath(args.mesh)
    if os.path.isfile(mesh):
        bundled = bundled_by_path(mesh, man)
    elif args.mesh in man:
        bundled = man[args.mesh]
        mesh = bundled["path"]
    else:
        _die(f"no such mesh file or bundled object: {args.mesh} (bundled: {', '.join(sorted(man))})")
    # A bundled object's scale, up axis and mass come from its manifest unless given.
    units, scale, up, notes = args.units, args.scale, args.up, []
    if bundled:
        given = []
        if units is None:
            units = "m"
            if not scale:
                scale = bundled["scale"]
                given.append(f"scale {scale:g}")
        if up is None:
            up = bundled["up"]
            given.append(f"up {up}")
        if given:
            notes.append(f"{', '.join(given)} from {os.path.relpath(bundled['manifest'], paths.REPO)}")
    units = units or "auto"
    up = up or "file"
    url, own = _bus_context(args, raw_argv)
    from .client import PlannerClient, settings
    from .runner import write_atomic
    from .script import SURFACE_NAMES
    from .supervisor import Supervisor
    out = os.path.abspath(args.out)
    os.makedirs(out, exist_ok=True)
    name = os.path.splitext(os.path.basename(mesh))[0]
    if bundled and "/" in bundled["name"]:
        name = bundled["name"].replace("/", "_")  # real/bottle_a -> object id real_bottle_a
    sup = Supervisor(out, [paths.models_dir(), os.path.dirname(mesh)], lcm_url=url, with_sim=False,
                     with_logger=False, allow_network=bool(url)) if own else None
    try:
        if sup:
            sup.start()
        with PlannerClient(lcm_url=url or None, resend_s=1.0) as c:
            if sup:
                sup.wait_ready(c)
                c.target = sup.instance("planner")
            else:
                c.wait_for_planner(timeout=20)
            uri = os.path.relpath(mesh, paths.models_dir()) if bundled else "file://" + mesh
            # mass 0: the planner takes a bundled object's manifest mass itself (and says so).
            st = c.load(name, uri=uri, units=units, scale=scale, up=up, replace=True, timeout=60)
            for n in notes:
                print(f"{name}: {n}")
            if units == "auto":
                guessed = any(w.startswith("units guessed") for w in st.warnings)
                print(f"{name}: --units auto chose scale {st.scale:g}"
                      + (" (guessed from the size)" if guessed else " (the size looks like metres)"))
            print(f"{name}: {st.message}")
            plan = c.plan(name, settings(candidates=1 if args.candidates == "paper" else 0), timeout=180)
            print(f"{name}: {st.num_triangles} triangles, {plan.num_generated} candidates generated, "
                  f"{plan.num_valid} valid ({plan.message})")
            print(f"{'rank':>4} {'id':>5} {'surface':<12} {'index mm':>9} {'area cm2':>15} {'e_n mm':>13} "
                  f"{'open mm':>8}")
            for x in plan.candidates[:args.top]:
                print(f"{x.rank:>4} {x.candidate_id:>5} {SURFACE_NAMES.get(x.surface_type, '?'):<12} "
                      f"{x.stability_index * 1e3:>9.2f} "
                      f"{' / '.join(f'{a * 1e4:.2f}' for a in x.contact_area_m2):>15} "
                      f"{' / '.join(f'{e * 1e3:.2f}' for e in x.contact_e_n_m):>13} {x.opening_m * 1e3:>8.1f}")
            sheet = c.snapshot(name, view="sheet", width=960, height=300, plan_request_id=plan.request_id, timeout=60)
            p = os.path.join(out, f"{name}_sheet.png")
            write_atomic(p, bytes(sheet.data))
            print(f"contact sheet: {p}")
    finally:
        if sup:
            sup.stop()
    return EXIT_OK


# -- up / down / status: a bus with a planner and a simulator that outlives the command
def _state_path(args):
    return os.path.abspath(os.path.join(args.state_dir, "up.json"))


def cmd_up(args, raw_argv):
    sp = _state_path(args)
    if os.path.exists(sp):
        st = json.load(open(sp))
        if _pid_alive(st.get("pid", -1)):
            _die(f"already up (pid {st['pid']}, {sp}): `quadgrasp down` first")
    os.makedirs(os.path.dirname(sp), exist_ok=True)
    log = open(os.path.join(os.path.dirname(sp), "up.log"), "w")
    inner = [sys.executable, "-m", "qgorch.cli", "_serve", "--state-dir", args.state_dir]
    if args.lcm_url:
        inner += ["--lcm-url", args.lcm_url]
        cmd = inner
    else:
        cmd = [paths.privbus(), "--new", "--", *inner]
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([os.path.join(paths.REPO, "orchestrator"),
                                         os.path.join(paths.build_dir(), "lcmtypes", "python"),
                                         env.get("PYTHONPATH", "")]).rstrip(os.pathsep)
    p = subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT, env=env, start_new_session=True)
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline:
        if os.path.exists(sp):
            st = json.load(open(sp))
            if st.get("ready"):
                print(f"up: planner {st['planner']} and simulator {st['sim']} on "
                      f"{st['bus']} (serve pid {st['pid']}); `quadgrasp status`, `quadgrasp down`")
                return EXIT_OK
        if p.poll() is not None:
            _die(f"the processes did not come up (exit {p.returncode}); see {log.name}", EXIT_FAIL)
        time.sleep(0.2)
    _die(f"the processes did not come up within 60 s; see {log.name}", EXIT_FAIL)


def _pid_alive(pid):
    try:
        os.kill(pid, 0)
        return True
    except (OSError, TypeError):
        return False


def cmd_serve(args, raw_argv):
    """(internal) Run a planner and a simulator until SIGTERM, restarting them if they die."""
    from .client import PlannerClient
    from .supervisor import Supervisor
    sp = _state_path(args)
    run_dir = os.path.dirname(sp)
    sup = Supervisor(run_dir, [paths.models_dir()], lcm_url=args.lcm_url, with_logger=False,
                     allow_network=bool(args.lcm_url), tag=f"up-{os.getpid()}")
    stop = {"now": False}
    signal.signal(signal.SIGTERM, lambda *_: stop.update(now=True))
    signal.signal(signal.SIGINT, lambda *_: stop.update(now=True))
    sup.start()
    with PlannerClient(lcm_url=args.lcm_url) as c:
        sup.wait_ready(c)
        st = {"pid": os.getpid(), "ready": True, "planner": sup.instance("planner"), "sim": sup.instance("sim"),
              "bus": args.lcm_url or "a private bus (scripts/privbus)", "netns": f"/proc/{os.getpid()}/ns/net",
              "env": {k: os.environ[k] for k in ("QG_PRIVBUS", "QG_PRIVBUS_NETNS", "LCM_DEFAULT_URL")
                      if k in os.environ}}
        with open(sp + ".tmp", "w") as f:
            json.dump(st, f)
        os.replace(sp + ".tmp", sp)
        while not stop["now"]:
            for role in ("planner", "sim"):
                why = sup.problem(role, c)
                if why:
                    sup.restart(role, c, why)
                    print(f"restarted {role}: {why}", flush=True)
            time.sleep(0.5)
    sup.stop()
    try:
        os.remove(sp)
    except OSError:
        pass
    return EXIT_OK


def cmd_down(args, raw_argv):
    sp = _state_path(args)
    if not os.path.exists(sp):
        _die(f"nothing is up ({sp} does not exist)", EXIT_FAIL)
    st = json.load(open(sp))
    pid = st.get("pid", -1)
    if not _pid_alive(pid):
        os.remove(sp)
        print("was not running (stale state removed)")
        return EXIT_OK
    os.kill(pid, signal.SIGTERM)
    deadline = time.monotonic() + 30
    while _pid_alive(pid) and time.monotonic() < deadline:
        time.sleep(0.1)
    if _pid_alive(pid):
        _die(f"pid {pid} did not stop within 30 s", EXIT_FAIL)
    print("down")
    return EXIT_OK


def cmd_status(args, raw_argv):
    """The processes heard on the bus (heartbeats for 2.5 s): the one `up` made, or --lcm-url's."""
    sp = _state_path(args)
    if not args.lcm_url and (os.path.exists(sp) or not _inside_private_bus()):
        if not os.path.exists(sp):
            _die(f"nothing is up ({sp} does not exist); for another bus pass --lcm-url", EXIT_FAIL)
        st = json.load(open(sp))
        if not _pid_alive(st.get("pid", -1)):
            _die(f"the serve process {st.get('pid')} is gone; `quadgrasp down` clears the state", EXIT_FAIL)
        try:
            same = os.readlink(f"/proc/{st['pid']}/ns/net") == os.readlink("/proc/self/ns/net")
        except OSError:
            same = False
        if same:
            return cmd_status_here(args, raw_argv)
        # Join the private bus's namespace to listen there.
        env = dict(os.environ)
        env["PYTHONPATH"] = os.pathsep.join([os.path.join(paths.REPO, "orchestrator"),
                                             os.path.join(paths.build_dir(), "lcmtypes", "python"),
                                             env.get("PYTHONPATH", "")]).rstrip(os.pathsep)
        env.update(st.get("env", {}))  # the private bus's markers and URL, as its processes have them
        rc = subprocess.call(["nsenter", f"--net=/proc/{st['pid']}/ns/net", "--", sys.executable, "-m",
                              "qgorch.cli", "_status_here"], env=env)
        return rc
    return cmd_status_here(args, raw_argv)


def cmd_status_here(args, raw_argv):
    from .client import PlannerClient
    url = getattr(args, "lcm_url", None)
    os.environ.setdefault("QG_ALLOW_NETWORK", "1" if url else os.environ.get("QG_ALLOW_NETWORK", ""))
    with PlannerClient(lcm_url=url) as c:
        time.sleep(2.5)
        now = time.monotonic()
        rows = sorted(c.heartbeats.values(), key=lambda x: (x[1].role, x[1].instance_id))
        if not rows:
            print("no process heard on the bus in 2.5 s")
            return EXIT_FAIL
        print(f"{'role':<8} {'instance':<28} {'pid':>7} {'up s':>8} {'queue':>5} {'busy':>4} {'done':>6} "
              f"{'failed':>6} {'age s':>5}")
        for t, hb in rows:
            print(f"{hb.role:<8} {hb.instance_id:<28} {hb.pid:>7} {hb.uptime_s:>8.0f} {hb.queue_length:>5} "
                  f"{'yes' if hb.busy else 'no':>4} {hb.requests_done:>6} {hb.requests_failed:>6} {now - t:>5.1f}")
    return EXIT_OK


def build_parser():
    ap = argparse.ArgumentParser(prog="quadgrasp", description=__doc__.split("\n\n")[0])
    sub = ap.add_subparsers(dest="cmd", required=True, metavar="COMMAND")

    def bus_opts(p):
        p.add_argument("--lcm-url", help="join this bus instead of bringing up a private one")
        p.add_argument("--start", action="store_true", help="with --lcm-url: also start a planner and a simulator there")

    def run_opts(p):
        bus_opts(p)
        p.add_argument("--join", action="store_true", help="use the bus and processes `quadgrasp up` started")
        p.add_argument("--state-dir", default=os.path.join(os.path.expanduser("~"), ".cache", "quadgrasp"))
        p.add_argument("--out", default="runs", help="folder of the run folders (default ./runs)")
        p.add_argument("--run", help="the run folder itself (default OUT/NAME-TIME)")
        p.add_argument("--resume", action="store_true", help="continue the latest (or --run) run of this script, "
                       "skipping the trials in its results.jsonl")
        p.add_argument("--executor", help="command line of the executor to start instead of the simulator "
                       "(e.g. 'python tests/python/fake_driver.py'); --instance-id is appended")
        p.add_argument("-q", "--quiet", action="store_true")

    p = sub.add_parser("demo", help="the bundled trial script: best convex vs best constriction on the nine objects")
    run_opts(p)
    p.add_argument("--objects", help="comma-separated names: only these of the nine (e.g. duck,tokkuri)")
    p = sub.add_parser("trial", help="run a trial script (YAML)")
    p.add_argument("file")
    run_opts(p)
    p = sub.add_parser("plan", help="plan one mesh: a table of candidates and a contact sheet",
                       description="Plan one mesh: a file, or a bundled object's name (duck, tokkuri, ... of "
                       "models/objects; real/bottle_a, real/vase2, ... of models/real). A bundled object "
                       "(also given by its file) takes its manifest's scale, up axis and mass unless "
                       "--units/--scale/--up say otherwise.")
    p.add_argument("mesh", help="a mesh file or a bundled name (duck, real/bottle_a)")
    p.add_argument("--units", default=None, choices=["auto", "m", "mm", "cm", "inch"],
                   help="units of the coordinates (default auto: guessed from the size; the scale chosen is "
                   "printed)")
    p.add_argument("--scale", type=float, default=0.0, help="factor after the units (default 1)")
    p.add_argument("--up", default=None, choices=["file", "x", "y", "z"],
                   help="the mesh's up axis, turned to z (default file: glTF is Y-up, a COLLADA file's "
                   "<up_axis>, other formats z)")
    p.add_argument("--candidates", default="search", choices=["search", "paper"],
                   help="the grasp search (default: approaches about each closing axis, grasp points along "
                   "the surfaces, planar pairs, width-profile constrictions) or the paper's fixed patterns")
    p.add_argument("--top", type=int, default=15)
    p.add_argument("--out", default=".")
    bus_opts(p)
    for name, hlp in (("up", "start a planner and a simulator on a bus that outlives the command"),
                      ("down", "stop what `up` started"), ("status", "the processes heard on the bus")):
        p = sub.add_parser(name, help=hlp)
        p.add_argument("--state-dir", default=os.path.join(os.path.expanduser("~"), ".cache", "quadgrasp"))
        p.add_argument("--lcm-url")
    p = sub.add_parser("report", help="(re)write a run folder's report.html and print its summary")
    p.add_argument("run_dir")
    p = sub.add_parser("_serve")
    p.add_argument("--state-dir", required=True)
    p.add_argument("--lcm-url")
    sub.add_parser("_status_here")
    return ap


def main(argv=None):
    raw = list(sys.argv[1:] if argv is None else argv)
    args = build_parser().parse_args(raw)
    try:
        paths.ensure_message_types()
    except paths.SetupError as e:
        _die(str(e), EXIT_SETUP)
    fn = {"demo": cmd_demo, "trial": cmd_trial, "plan": cmd_plan, "up": cmd_up, "down": cmd_down,
          "status": cmd_status, "report": cmd_report, "_serve": cmd_serve, "_status_here": cmd_status_here}[args.cmd]
    try:
        return fn(args, raw) or EXIT_OK
    except paths.SetupError as e:
        _die(str(e), EXIT_SETUP)


if __name__ == "__main__":
    sys.exit(main())

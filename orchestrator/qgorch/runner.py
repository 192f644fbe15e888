"""Run a trial script on a bus: load, plan and draw each object, execute the selected
candidates, write the run folder (docs/orchestrator.md). Every finished trial is appended to
results.jsonl, flushed and fsynced before the next one starts; --resume skips the keys there.
A planner or executor that dies or hangs is restarted by the supervisor (when this run owns
it); the trial it took down is recorded as failed with the reason, and the run goes on.
"""
from __future__ import annotations

import datetime
import json
import os
import sys
import time

import quadgrasp

from . import paths
from .client import PHASES, REASONS, BusError, BusTimeout, ExecutorLost, settings
from .script import SURFACE_NAMES

S = quadgrasp.status


def utc_now():
    return datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ")


def append_jsonl(path, record):
    """One line, flushed and fsynced: a record that was written survives a crash."""
    with open(path, "a") as f:
        f.write(json.dumps(record, sort_keys=True) + "\n")
        f.flush()
        os.fsync(f.fileno())


def read_jsonl(path):
    """The complete records of a .jsonl file (a torn last line, from a crash, is dropped)."""
    out = []
    if not os.path.exists(path):
        return out
    with open(path) as f:
        for line in f:
            line = line.strip()
            if not line:
                continue
            try:
                out.append(json.loads(line))
            except ValueError:
                print(f"warning: {path}: an incomplete record was skipped", file=sys.stderr)
    return out


def write_atomic(path, data):
    tmp = path + ".tmp"
    with open(tmp, "wb") as f:
        f.write(data)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)


def kind_of(surface_type):
    return "constriction" if surface_type in (3, 4, 6) else "convex"


def describe(c):
    if c is None:
        return None
    return {"candidate_id": c.candidate_id, "rank": c.rank, "surface": SURFACE_NAMES.get(c.surface_type, "?"),
            "kind": kind_of(c.surface_type), "stability_index_mm": c.stability_index * 1e3}


class Progress:
    def __init__(self, total, quiet=False):
        self.total, self.done, self.t0, self.quiet = total, 0, time.monotonic(), quiet

    def line(self, text):
        if self.quiet:
            return
        el = time.monotonic() - self.t0
        print(f"[{self.done}/{self.total} {el:5.0f} s] {text}", flush=True)


class Runner:
    def __init__(self, script, client, run_dir, supervisor=None, use_uri=True, resume=False,
                 quiet=False, trial_timeout=180.0):
        self.script = script
        self.c = client
        self.run_dir = run_dir
        self.sup = supervisor
        self.use_uri = use_uri
        self.resume = resume
        self.quiet = quiet
        self.trial_timeout = trial_timeout
        self.images = os.path.join(run_dir, "images")
        os.makedirs(self.images, exist_ok=True)
        self.results_path = os.path.join(run_dir, "results.jsonl")
        self.plans_path = os.path.join(run_dir, "plans.jsonl")
        self.done_keys = {r["key"] for r in read_jsonl(self.results_path)} if resume else set()
        self.planned = {r["object"] for r in read_jsonl(self.plans_path)} if resume else set()
        self.planner = supervisor.instance("planner") if supervisor else None
        self.sim = supervisor.instance("sim") if supervisor else None
        self.meshes = {}

    # -- the object on the bus
    def _mesh_args(self, o):
        if self.use_uri:
            # A bundled object by its path under models/ ("objects/duck.ply", "real/bottle_a.obj").
            return {"uri": os.path.relpath(o.mesh_path, paths.models_dir()) if o.bundled else "file://" + o.mesh_path}
        if o.name not in self.meshes:
            import trimesh
            m = trimesh.load(o.mesh_path, force="mesh", process=False)
            self.meshes[o.name] = (m.vertices, m.faces)
        v, t = self.meshes[o.name]
        return {"vertices": v, "triangles": t}

    def _units(self, o):
        return o.units

    def _settings(self, o):
        fields = dict(self.script.planner)
        if self.script.gripper_json:
            fields["gripper_json"] = self.script.gripper_json
        if o.placement is not None:
            fields["placement_position_m"] = list(o.placement[0])
            fields["placement_quaternion"] = list(o.placement[1])
        return settings(**fields)

    def _ensure(self, role, why=""):
        """Restart `role` if this run owns it and it is dead or hung (or `why` says so)."""
        if not self.sup or role not in self.sup.procs:
            return ""
        problem = why or self.sup.problem(role, self.c)
        if problem:
            self.sup.restart(role, self.c, problem)
            self._print(f"{role} restarted ({problem})")
        return problem

    def _print(self, s):
        if not self.quiet:
            print(s, flush=True)

    def plan_object(self, o):
        """Load, plan and draw one object: (plan message or None, plans.jsonl record)."""
        rec = {"object": o.name, "mesh": o.mesh_path}
        for attempt in (1, 2):
            self._ensure("planner")
            try:
                self.c.target = self.planner or ""
                m = self._mesh_args(o)
                st = self.c.load(o.name, units=o.units, scale=o.scale, up=o.up, mass_kg=o.mass_kg, friction=o.friction,
                                 name=o.name, replace=True, timeout=60, **m)
                t0 = time.perf_counter()
                plan = self.c.plan(o.name, self._settings(o), timeout=180)
                rec["plan_s"] = time.perf_counter() - t0
                rec.update(status="OK", message=plan.message, triangles=st.num_triangles,
                           gripper_name=plan.gripper_name, gripper_hash=plan.gripper_hash,
                           generated=plan.num_generated, valid=plan.num_valid,
                           best_convex=describe(next((x for x in plan.candidates if x.surface_type in (1, 2, 5)), None)),
                           best_constriction=describe(next((x for x in plan.candidates if x.surface_type in (3, 4, 6)),
                                                           None)))
                try:
                    sheet = self.c.snapshot(o.name, view="sheet", width=960, height=300,
                                            plan_request_id=plan.request_id, timeout=60)
                    p = os.path.join(self.images, f"{o.name}_sheet.png")
                    write_atomic(p, bytes(sheet.data))
                    rec["sheet"] = os.path.relpath(p, self.run_dir)
                except (BusError, BusTimeout) as e:
                    rec["sheet_error"] = str(e)
                return plan, rec
            except BusError as e:
                rec.update(status="ORCHESTRATOR_PLAN_FAILED", message=str(e))
                return None, rec
            except BusTimeout as e:
                rec.update(status="ORCHESTRATOR_PLAN_FAILED", message=f"attempt {attempt}: {e}")
                if attempt == 2 or not self._ensure("planner", f"no reply from the planner ({e})"):
                    return None, rec
                rec["planner_restarted"] = str(e)
        return None, rec

    # -- trials
    def _save_images(self, o, cand_id, repeat, snapshots):
        out = {}
        for s in snapshots:
            if s.status != S.OK or not s.size:
                continue
            p = os.path.join(self.images, f"{o.name}_c{cand_id}_r{repeat}_{s.phase}.png")
            write_atomic(p, bytes(s.data))
            out[s.phase] = os.path.relpath(p, self.run_dir)
        return out

    def _execute(self, o, cand, repeat, seed):
        t = o.trial
        return self.c.execute(
            o.name, cand, settings_msg=self._settings(o), units=o.units, scale=o.scale, up=o.up, mass_kg=o.mass_kg,
            friction=o.friction, placement=o.placement, lift_height_m=t["lift_height_m"],
            hold_time_s=t["hold_time_s"], grip_force_n=t["grip_force_n"], disturb=t["disturb"],
            disturb_rate=t["disturb_rate"], disturb_max=t["disturb_max"], slip_limit_mm=t["slip_limit_mm"],
            slip_limit_deg=t["slip_limit_deg"], max_sim_time_s=t["max_sim_time_s"], seed=seed,
            snapshot_phases=t["snapshots"], snapshot_size=(320, 240), timeout=self.trial_timeout, check=False,
            **self._mesh_args(o))

    def trial_record(self, o, sel, repeat, seed, cand, key, skipped):
        base = {"key": key, "object": o.name, "selection": sel.label, "repeat": repeat, "seed": seed,
                "mass_kg": o.mass_kg, "grip_force_limit_n": o.trial["grip_force_n"], "skipped": skipped,
                "candidate_id": cand.candidate_id, "rank": cand.rank,
                "surface": SURFACE_NAMES.get(cand.surface_type, "?"), "kind": kind_of(cand.surface_type),
                "stability_index_mm": cand.stability_index * 1e3, "mu_sum_e_n_mm": cand.mu_sum_e_n_m * 1e3,
                "contact_area_cm2": [a * 1e4 for a in cand.contact_area_m2],
                "e_n_mm": [e * 1e3 for e in cand.contact_e_n_m]}
        return base

    def run_trial(self, o, sel, cand, repeat, seed, key, skipped):
        """Execute one candidate; returns the record (never raises for bus trouble)."""
        rec = self.trial_record(o, sel, repeat, seed, cand, key, skipped)
        self._ensure("sim")
        self.c.target = self.sim or ""
        try:
            trial = self._execute(o, cand, repeat, seed)
        except ExecutorLost as e:
            why = str(e)
            self._ensure("sim", why)
            rec.update(status="ORCHESTRATOR_EXECUTOR_LOST", held=False, dropped=False, reason="ERROR",
                       failure_message=f"the executor died or hung during the trial (restarted): {why}",
                       images={}, finished=utc_now())
            return rec, None
        except BusTimeout as e:
            why = str(e)
            self._ensure("sim", why)
            rec.update(status="ORCHESTRATOR_TIMEOUT", held=False, dropped=False, reason="ERROR",
                       failure_message=f"no result: {why}", images={}, finished=utc_now())
            return rec, None
        r = trial.result
        rec.update(status=quadgrasp_status_name(r.status), held=bool(r.held), dropped=bool(r.dropped),
                   torque_sustained_nm=r.max_torque_sustained_nm, slip_mm=r.slip_mm, slip_deg=r.slip_deg,
                   grip_force_n=r.grip_force_n, contact_count=r.contact_count,
                   reason=REASONS[r.failure_reason] if 0 <= r.failure_reason < len(REASONS) else str(r.failure_reason),
                   failure_message=r.failure_message or ("" if r.status == S.OK else r.message),
                   message=r.message, phase_reached=PHASES[r.phase_reached] if 0 <= r.phase_reached < 10 else "?",
                   sim_time_s=r.sim_time_s, wall_time_s=r.wall_time_s, executor=r.responder,
                   mass_model=r.mass_model, gripper_name=r.gripper_name, gripper_hash=r.gripper_hash,
                   images=self._save_images(o, cand.candidate_id, repeat, trial.snapshots), finished=utc_now())
        return rec, r

    def run(self):
        s = self.script
        trials = list(s.trials())
        prog = Progress(len(trials), self.quiet)
        prog.done = 0
        by_object = {}
        for o in s.objects:
            plan, rec = self.plan_object(o)
            if o.name not in self.planned:
                append_jsonl(self.plans_path, rec)
            by_object[o.name] = plan
            if plan is None:
                prog.line(f"{o.name}: planning failed: {rec.get('message')}")
            else:
                bc, bk = rec.get("best_convex"), rec.get("best_constriction")
                prog.line(f"{o.name}: planned in {rec['plan_s']:.2f} s, {plan.num_valid} valid; best convex "
                          f"{'#%d' % bc['candidate_id'] if bc else '-'}, best constriction "
                          f"{'#%d' % bk['candidate_id'] if bk else '-'}")
            for sel in o.select:
                ranked = [x for x in (plan.candidates if plan else []) if x.surface_type in sel.kinds]
                for repeat in range(int(o.trial["repeats"])):
                    seed = s.seed + repeat
                    if sel.mode == "top":
                        picks = [(c, f"{o.name}/{sel.label.replace(' ', '-')}/c{c.candidate_id}/r{repeat}")
                                 for c in ranked[:sel.count]]
                    else:
                        picks = [(None, f"{o.name}/{sel.label.replace(' ', '-')}/r{repeat}")]
                    for cand, key in picks:
                        prog.done += 1
                        if key in self.done_keys:
                            prog.line(f"{key}: done in an earlier run (--resume)")
                            continue
                        if plan is None:
                            rec = {"key": key, "object": o.name, "selection": sel.label, "repeat": repeat,
                                   "seed": seed, "status": "ORCHESTRATOR_PLAN_FAILED", "held": False,
                                   "reason": "ERROR", "failure_message": rec.get("message", ""), "images": {},
                                   "finished": utc_now()}
                        elif sel.mode == "top":
                            rec, _ = self.run_trial(o, sel, cand, repeat, seed, key, [])
                        else:
                            rec = self.best_of(o, sel, ranked, repeat, seed, key)
                        append_jsonl(self.results_path, rec)
                        self.done_keys.add(key)
                        prog.line(summary_of(rec))
        return read_jsonl(self.results_path)

    def best_of(self, o, sel, ranked, repeat, seed, key):
        """The best candidate of a kind the executor can carry out: past the ones it reports
        unreachable or colliding, at most sel.tries."""
        skipped = []
        rec = None
        for cand in ranked[:sel.tries]:
            rec, r = self.run_trial(o, sel, cand, repeat, seed, key, list(skipped))
            if r is not None and r.status == S.OK and REASONS[r.failure_reason] in ("UNREACHABLE", "COLLISION"):
                skipped.append({"candidate_id": cand.candidate_id, "reason": REASONS[r.failure_reason],
                                "message": r.failure_message})
                continue
            return rec
        if rec is None:
            return {"key": key, "object": o.name, "selection": sel.label, "repeat": repeat, "seed": seed,
                    "status": "NO_CANDIDATE", "held": False, "reason": "NONE", "failure_message":
                    f"the plan has no valid {sel.label.split(' ', 1)[1]} candidate", "images": {},
                    "skipped": skipped, "finished": utc_now()}
        rec["failure_message"] = (rec.get("failure_message") or "") + \
            f" (all {len(skipped)} candidates tried were not executable)"
        return rec


def quadgrasp_status_name(code):
    import qgbus
    return qgbus.status_name(code)


def summary_of(rec):
    if rec.get("candidate_id") is None:
        return f"{rec['key']}: {rec.get('status')} {rec.get('failure_message', '')}"
    what = (f"held, sustained {rec.get('torque_sustained_nm', 0):.3f} N*m at {rec.get('grip_force_n', 0):.0f} N"
            if rec.get("held") else f"{rec.get('reason', '?').lower()}: {rec.get('failure_message', '')[:70]}")
    if rec.get("status") not in ("OK", None):
        what = f"{rec['status']}: {rec.get('failure_message', '')[:80]}"
    return (f"{rec['key']}: #{rec['candidate_id']} {rec.get('surface')} (index "
            f"{rec.get('stability_index_mm', 0):.2f} mm): {what}")

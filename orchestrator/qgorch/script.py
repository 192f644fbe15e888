"""Trial scripts (YAML, docs/orchestrator.md): loaded and validated before anything starts.

load_script(path) returns a Script or raises ScriptError listing every mistake found, each as
"FILE:LINE: FIELD: what is wrong" (all of them at once, not the first only).
"""
from __future__ import annotations

import copy
import difflib
import json
import math
import os
import re
from dataclasses import dataclass, field

import yaml

from . import paths

PHASES = ("QUEUED", "PLANNING_PATH", "PRE_GRASP", "APPROACH", "CLOSE", "LIFT", "HOLD",
          "DISTURB", "DONE", "FAILED")
DISTURB = ("none", "torque", "tilt", "force")
UNITS = ("auto", "m", "mm", "cm", "inch")
UP_AXES = ("file", "x", "y", "z")
KINDS = {  # selection kind -> surface types (grasp_candidate.* codes)
    "any": (1, 2, 3, 4, 5, 6), "convex": (1, 2, 5), "constriction": (3, 4, 6), "ellipsoid": (1,),
    "cylinder": (2,), "hyperboloid": (3,), "two_surface": (4,), "planar": (5,), "profile": (6,),
}
SURFACE_NAMES = {1: "ellipsoid", 2: "cylinder", 3: "hyperboloid", 4: "two_surface", 5: "planar", 6: "profile"}
_ID = re.compile(r"^[A-Za-z0-9_.-]{1,64}$")

TRIAL_DEFAULTS = {
    "lift_height_m": 0.10, "hold_time_s": 1.0, "grip_force_n": 0.0, "disturb": "torque",
    "disturb_rate": 0.2, "disturb_max": 0.0, "slip_limit_mm": 5.0, "slip_limit_deg": 5.0,
    "max_sim_time_s": 30.0, "snapshots": ["APPROACH", "LIFT", "HOLD", "DONE", "FAILED"],
    "repeats": 1,
}
# (low, high) inclusive bounds of the numeric trial fields
TRIAL_RANGES = {
    "lift_height_m": (0.0, 0.5), "hold_time_s": (0.0, 60.0), "grip_force_n": (0.0, 1000.0),
    "disturb_rate": (0.0, 1000.0), "disturb_max": (0.0, 1e4), "slip_limit_mm": (0.0, 100.0),
    "slip_limit_deg": (0.0, 90.0), "max_sim_time_s": (0.0, 600.0),
}
PLANNER_FIELDS = {  # planner_settings fields a script may set, with their kinds
    "error_levels_m": "levels", "pad_depth_m": "pos", "friction_mu": "pos", "grip_force_n": "pos",
    "stroke_m": "pos", "pad_width_m": "pos", "pad_length_m": "pos", "pad_stiffness_pa_m": "pos",
    "max_force_n": "pos", "max_candidates": "count", "surface_types": "count",
    "stress_method": "count", "no_support_plane": "bool", "support_plane_height_m": "num",
    "candidates": "candidates",
}
CANDIDATES = {"search": 0, "paper": 1}  # planner_settings.CANDIDATES_*


class ScriptError(ValueError):
    def __init__(self, problems):
        self.problems = problems
        super().__init__("the trial script has " + (f"{len(problems)} mistakes" if len(problems) > 1
                                                    else "a mistake") + ":\n  " + "\n  ".join(problems))


def _gripper(c, g, base):
    """The trial script's `gripper:` (a gripper description file, models/gripper.json format):
    (absolute path, text). The planner and the executor validate it in full; here: that it is
    there, JSON, of the format, and small enough for a message."""
    if not isinstance(g, str) or not g:
        c.note("gripper", f"must be the path of a gripper description (models/gripper.json format), got {g!r}")
        return "", ""
    p = os.path.abspath(os.path.join(base, os.path.expanduser(g)))
    try:
        with open(p, "rb") as f:
            raw = f.read(65537)
    except OSError as e:
        c.note("gripper", f"cannot read {p}: {e.strerror or e}")
        return "", ""
    if len(raw) > 65536:
        c.note("gripper", f"{p} is larger than 64 KiB: not a gripper description")
        return "", ""
    try:
        text = raw.decode("utf-8")
        doc = json.loads(text)
    except (UnicodeDecodeError, ValueError) as e:
        c.note("gripper", f"{p} is not JSON: {e}")
        return "", ""
    if not isinstance(doc, dict) or doc.get("format") != "quadgrasp-gripper-1":
        c.note("gripper", f"{p} is not a gripper description (its format must be \"quadgrasp-gripper-1\")")
        return "", ""
    return p, text


@dataclass
class Selection:
    mode: str            # "best" or "top"
    kinds: tuple         # surface type codes
    label: str           # "best constriction", "top 3"
    count: int = 1       # top k
    tries: int = 4       # best: candidates tried past unexecutable ones


@dataclass
class ObjectSpec:
    name: str
    mesh_path: str       # absolute path
    bundled: bool
    units: str
    scale: float
    mass_kg: float
    up: str              # file | x | y | z (object_load.UP_*)
    friction: float
    placement: tuple | None   # ((x, y, z), (w, x, y, z)) or None = the PA10's default
    trial: dict
    select: list


@dataclass
class Script:
    path: str
    name: str
    seed: int
    planner: dict
    objects: list = field(default_factory=list)
    text: str = ""
    gripper_path: str = ""   # the script's gripper file ("" = each process's own)
    gripper_json: str = ""   # its text, sent in planner_settings.gripper_json to the planner and the executor

    def trials(self):
        """(object, selection, repeat) in run order."""
        for o in self.objects:
            for s in o.select:
                for r in range(int(o.trial["repeats"])):
                    yield o, s, r


REAL_FORMAT = "quadgrasp-real-manifest-1"


def _manifest():
    """The bundled objects by name: models/objects/manifest.json's under their names ("duck"),
    models/real/manifest.json's under "real/" + name ("real/bottle_a"), the names that
    quadgrasp_plan and quadgrasp_sim_trial accept too. Each entry is the manifest's own dict
    plus "path" (the mesh file), "manifest" (its file), "scale" (to metres) and "up" (x|y|z).
    The one reader of both manifests on the Python side."""
    out = {}
    for folder in ("objects", "real"):
        p = os.path.join(paths.models_dir(), folder, "manifest.json")
        if folder != "objects" and not os.path.isfile(p):
            continue
        with open(p) as f:
            m = json.load(f)
        if isinstance(m, dict) and m.get("format") not in (None, REAL_FORMAT):
            raise ValueError(f"{p}: unknown manifest format {m.get('format')!r}")
        for o in (m["objects"] if isinstance(m, dict) else m):
            name = o["name"] if folder == "objects" else f"{folder}/{o['name']}"
            out[name] = dict(o, name=name, path=os.path.join(paths.models_dir(), folder, o["file"]),
                             manifest=p, scale=float(o.get("scale", 1.0)), up=o.get("up", "z"))
    return out


def bundled_by_path(path, manifest=None):
    """The manifest entry of a mesh file that a bundled manifest lists, else None."""
    man = _manifest() if manifest is None else manifest
    real = os.path.realpath(path)
    for o in man.values():
        if os.path.realpath(o["path"]) == real:
            return o
    return None


class _Checker:
    def __init__(self, path):
        self.path = path
        self.problems = []
        self.lines = {}

    def note(self, where, msg):
        line = self.lines.get(where)
        if line is None:  # the nearest enclosing field with a line
            w = where
            while line is None and w:
                parent = re.sub(r"(\.[^.\[]+|\[\d+\])$", "", w)
                w = parent if parent != w else ""  # a top-level field: the file's first line
                line = self.lines.get(w)
        loc = f"{os.path.basename(self.path)}:{line}" if line else os.path.basename(self.path)
        self.problems.append(f"{loc}: {where or '(top)'}: {msg}")

    MAX_DEPTH = 32        # a trial script is a few levels deep
    MAX_NODES = 200_000   # aliases can repeat a node many times over (an "alias bomb")

    def to_py(self, node, where="", depth=0, path=None):
        """YAML node -> Python value, recording each field's line. Safe: only plain YAML scalars
        are constructed (a python/... tag is a mistake), nesting is limited, a recursive alias or
        an alias bomb is a mistake; each is noted at its field and read as None."""
        self.lines[where] = node.start_mark.line + 1
        self.nodes = getattr(self, "nodes", 0) + 1
        path = path or set()
        if depth > self.MAX_DEPTH:
            self.note(where, f"is nested deeper than {self.MAX_DEPTH} levels")
            return None
        if self.nodes > self.MAX_NODES:
            if self.nodes == self.MAX_NODES + 1:
                self.note(where, f"the script has more than {self.MAX_NODES} values (aliases repeating aliases?)")
            return None
        if id(node) in path:
            self.note(where, "refers to itself (a recursive alias)")
            return None
        if isinstance(node, yaml.MappingNode):
            out = {}
            inner = path | {id(node)}
            for k, v in node.value:
                key = k.value if isinstance(k, yaml.ScalarNode) else str(k.value)[:40]
                sub = f"{where}.{key}" if where else key
                if key in out:
                    self.lines[sub] = k.start_mark.line + 1
                    self.note(sub, "given twice")
                out[key] = self.to_py(v, sub, depth + 1, inner)
            return out
        if isinstance(node, yaml.SequenceNode):
            inner = path | {id(node)}
            return [self.to_py(v, f"{where}[{i}]", depth + 1, inner) for i, v in enumerate(node.value)]
        if node.tag == "tag:yaml.org,2002:str":
            return node.value
        try:
            return yaml.constructor.SafeConstructor().construct_object(node, deep=True)
        except (yaml.YAMLError, ValueError, TypeError, OverflowError) as e:
            problem = getattr(e, "problem", None) or str(e).split("\n")[0]
            self.note(where, f"cannot be read as a value ({node.tag.replace('tag:yaml.org,2002:', '!!')} "
                             f"{node.value!r}): {problem}")
            return None

    def number(self, d, key, where, lo=None, hi=None, integer=False, positive=False):
        v = d[key]
        w = f"{where}.{key}" if where else key
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            self.note(w, f"must be a {'whole ' if integer else ''}number, got {v!r}")
            return None
        if integer and v != int(v):
            self.note(w, f"must be a whole number, got {v!r}")
            return None
        if positive and not v > 0:
            self.note(w, f"must be > 0, got {v!r}")
            return None
        if lo is not None and (v < lo or v > hi):
            self.note(w, f"must be in [{lo}, {hi}], got {v!r}")
            return None
        return v

    def unknown(self, d, allowed, where):
        for k in d:
            if k not in allowed:
                near = difflib.get_close_matches(str(k), list(allowed), n=1, cutoff=0.6)
                hint = f" (did you mean {near[0]}?)" if near else f" (known: {', '.join(sorted(allowed))})"
                self.note(f"{where}.{k}" if where else k, "unknown field" + hint)


def _trial(c, d, where, base):
    out = dict(base)
    if d is None:
        return out
    if not isinstance(d, dict):
        c.note(where, f"must be a mapping of trial settings, got {type(d).__name__}")
        return out
    c.unknown(d, TRIAL_DEFAULTS, where)
    for k, v in d.items():
        if k in TRIAL_RANGES:
            lo, hi = TRIAL_RANGES[k]
            x = c.number(d, k, where, lo, hi)
            if x is not None:
                out[k] = float(x)
        elif k == "disturb":
            if v not in DISTURB:
                c.note(f"{where}.disturb", f"must be one of {', '.join(DISTURB)}, got {v!r}")
            else:
                out[k] = v
        elif k == "snapshots":
            if not isinstance(v, list) or any(p not in PHASES for p in v):
                bad = [p for p in (v if isinstance(v, list) else [v]) if p not in PHASES]
                c.note(f"{where}.snapshots", f"must be a list of phases ({', '.join(PHASES)}); "
                       f"not phases: {bad!r}")
            else:
                out[k] = list(v)
        elif k == "repeats":
            x = c.number(d, k, where, 1, 100, integer=True)
            if x is not None:
                out[k] = int(x)
    # The trial must fit in its time limit: about 3.5 s of approach, closing and lifting, the
    # hold, and room for the disturbance.
    limit = out["max_sim_time_s"] or 30.0
    if ("hold_time_s" in d or "max_sim_time_s" in d) and out["hold_time_s"] + 5.0 > limit:
        field_ = "hold_time_s" if "hold_time_s" in d else "max_sim_time_s"
        c.note(f"{where}.{field_}", f"hold_time_s {out['hold_time_s']:g} s does not fit in max_sim_time_s "
               f"{limit:g} s (the approach, closing and lift take about 3.5 s, then the disturbance): "
               "raise max_sim_time_s")
    return out


def _select(c, v, where):
    if v is None:
        return None
    if not isinstance(v, list) or not v:
        c.note(where, "must be a non-empty list of selections (e.g. - best: constriction)")
        return None
    out = []
    for i, s in enumerate(v):
        w = f"{where}[{i}]"
        if not isinstance(s, dict) or (("best" in s) == ("top" in s)):
            c.note(w, "each selection is either {best: KIND} or {top: K} (optionally with types / tries)")
            continue
        c.unknown(s, ("best", "top", "types", "tries"), w)
        if "best" in s:
            kind = s["best"]
            if not isinstance(kind, str) or kind not in KINDS:
                c.note(f"{w}.best", f"must be one of {', '.join(KINDS)}, got {kind!r}")
                continue
            tries = 4
            if "tries" in s:
                t = c.number(s, "tries", w, 1, 50, integer=True)
                tries = int(t) if t is not None else 4
            label = f"best {kind}"
            out.append(Selection("best", KINDS[kind], label, 1, tries))
        else:
            k = c.number(s, "top", w, 1, 200, integer=True)
            types = s.get("types", ["any"])
            if not isinstance(types, list) or any(not isinstance(t, str) or t not in KINDS for t in types):
                c.note(f"{w}.types", f"must be a list of {', '.join(KINDS)}, got {types!r}")
                continue
            codes = tuple(sorted({x for t in types for x in KINDS[t]}))
            if k is not None:
                out.append(Selection("top", codes, f"top {int(k)}" + ("" if types == ["any"] else
                                                                    f" {'/'.join(types)}"), int(k), 1))
    return out


def load_script(path, text=None):
    """Load and validate a trial script; raises ScriptError with every mistake."""
    path = os.path.abspath(path)
    if text is None:
        try:
            with open(path) as f:
                text = f.read()
        except OSError as e:
            raise ScriptError([f"{path}: cannot read the trial script: {e.strerror}"]) from e
    c = _Checker(path)
    try:
        node = yaml.compose(text)
    except RecursionError as e:
        raise ScriptError([f"{os.path.basename(path)}: not valid YAML: nested too deeply"]) from e
    except yaml.YAMLError as e:
        mark = getattr(e, "problem_mark", None)
        line = f":{mark.line + 1}" if mark else ""
        raise ScriptError([f"{os.path.basename(path)}{line}: not valid YAML: "
                           f"{getattr(e, 'problem', None) or e}"]) from e
    if node is None or not isinstance(node, yaml.MappingNode):
        raise ScriptError([f"{os.path.basename(path)}: a trial script is a YAML mapping with "
                           "name, objects, ... (docs/orchestrator.md)"])
    d = c.to_py(node)
    c.unknown(d, ("name", "seed", "gripper", "planner", "trial", "select", "objects"), "")
    name = d.get("name", os.path.splitext(os.path.basename(path))[0])
    if not isinstance(name, str) or not _ID.match(name):
        c.note("name", f"must be 1..64 characters of [A-Za-z0-9_.-], got {name!r}")
    seed = 1
    if "seed" in d:
        s = c.number(d, "seed", "", 0, 2**62, integer=True)
        seed = int(s) if s is not None else 1
    planner = {}
    if "planner" in d:
        p = d["planner"]
        if not isinstance(p, dict):
            c.note("planner", "must be a mapping of planner_settings fields")
        else:
            c.unknown(p, PLANNER_FIELDS, "planner")
            for k, kind in PLANNER_FIELDS.items():
                if k not in p:
                    continue
                if kind == "levels":
                    v = p[k]
                    if (not isinstance(v, list) or not v or not all(
                            isinstance(x, (int, float)) and not isinstance(x, bool) and 0 < x <= 0.1 for x in v)):
                        c.note(f"planner.{k}", f"must be a list of levels in (0, 0.1] m, got {v!r}")
                    else:
                        planner[k] = [float(x) for x in v]
                elif kind == "candidates":
                    if not isinstance(p[k], str) or p[k] not in CANDIDATES:
                        c.note(f"planner.{k}", f"must be one of {', '.join(CANDIDATES)}, got {p[k]!r}")
                    else:
                        planner[k] = CANDIDATES[p[k]]
                elif kind == "bool":
                    if not isinstance(p[k], bool):
                        c.note(f"planner.{k}", f"must be true or false, got {p[k]!r}")
                    else:
                        planner[k] = p[k]
                else:
                    x = c.number(p, k, "planner", integer=kind == "count", positive=kind == "pos")
                    if x is not None:
                        planner[k] = int(x) if kind == "count" else float(x)
    trial = _trial(c, d.get("trial"), "trial", TRIAL_DEFAULTS)
    select = _select(c, d.get("select"), "select") or [Selection("best", KINDS["convex"], "best convex"),
                                                       Selection("best", KINDS["constriction"], "best constriction")]
    objs = d.get("objects")
    gripper_path, gripper_json = "", ""
    if "gripper" in d:
        gripper_path, gripper_json = _gripper(c, d["gripper"], os.path.dirname(path))
    script = Script(path=path, name=name if isinstance(name, str) else "run", seed=seed, planner=planner, text=text,
                    gripper_path=gripper_path, gripper_json=gripper_json)
    if not isinstance(objs, list) or not objs:
        c.note("objects", "must be a non-empty list of objects (- name: ..., mesh: ...)")
        objs = []
    try:
        manifest = _manifest()
    except (OSError, ValueError):
        manifest = {}
    seen = set()
    base = os.path.dirname(path)
    for i, o in enumerate(objs):
        w = f"objects[{i}]"
        if not isinstance(o, dict):
            c.note(w, "must be a mapping (name, mesh, ...)")
            continue
        c.unknown(o, ("name", "mesh", "units", "scale", "up", "mass_kg", "friction", "placement", "trial",
                      "select"), w)
        default_name = None
        if isinstance(o.get("mesh"), str) and o.get("mesh"):
            default_name = re.sub(r"[^A-Za-z0-9_.-]", "_", o["mesh"] if o["mesh"] in manifest else
                                  os.path.splitext(os.path.basename(o["mesh"]))[0])[:64]
        nm = o.get("name", default_name)
        if not isinstance(nm, str) or not _ID.match(nm):
            c.note(f"{w}.name", f"must be 1..64 characters of [A-Za-z0-9_.-], got {nm!r}")
            nm = f"object{i}"
        elif nm in seen:
            c.note(f"{w}.name", f"{nm!r} is used twice: object names are ids on the bus")
        seen.add(nm)
        mesh = o.get("mesh")
        bundled = False
        mesh_path = ""
        if not isinstance(mesh, str) or not mesh:
            c.note(f"{w}.mesh", "is required: a bundled object's name "
                   f"({', '.join(sorted(manifest)) or 'none found'}) or a mesh file path")
        entry = None
        if not isinstance(mesh, str) or not mesh:
            c.note(f"{w}.mesh", "is required: a bundled object's name "
                   f"({', '.join(sorted(manifest)) or 'none found'}) or a mesh file path")
        elif mesh in manifest:
            entry = manifest[mesh]
            mesh_path = entry["path"]
        else:
            mesh_path = os.path.abspath(os.path.join(base, os.path.expanduser(mesh)))
            if not os.path.isfile(mesh_path):
                c.note(f"{w}.mesh", f"no such file: {mesh_path} (and not a bundled object: "
                       f"{', '.join(sorted(manifest))})")
            else:
                entry = bundled_by_path(mesh_path, manifest)  # a bundled file given by its path
        bundled = entry is not None
        # A bundled object's scale, up axis and mass come from its manifest unless given here.
        units = o.get("units", "m")
        if not isinstance(units, str) or units not in UNITS:
            c.note(f"{w}.units", f"must be one of {', '.join(UNITS)}, got {units!r}")
        scale = float(entry["scale"]) if bundled and "units" not in o else 1.0
        if "scale" in o:
            s = c.number(o, "scale", w, positive=True)
            scale = float(s) if s is not None else 1.0
        up = entry["up"] if bundled else "file"
        if "up" in o:
            if not isinstance(o["up"], str) or o["up"] not in UP_AXES:
                c.note(f"{w}.up", f"must be one of {', '.join(UP_AXES)} (the mesh's up axis: file = as the file "
                       f"declares, glTF Y, a COLLADA file's <up_axis>, else z), got {o['up']!r}")
            else:
                up = o["up"]
        mass = float(entry.get("mass_kg", 0.0)) if bundled else 0.0
        if "mass_kg" in o:
            m = c.number(o, "mass_kg", w, positive=True)
            if m is not None and m > 100:
                c.note(f"{w}.mass_kg", f"must be at most 100 kg, got {m!r}")
            mass = float(m) if m is not None else mass
        friction = 0.5
        if "friction" in o:
            f_ = c.number(o, "friction", w, 0, 5)
            friction = float(f_) if f_ is not None else 0.5
        placement = None
        if "placement" in o:
            p = o["placement"]
            pw = f"{w}.placement"
            if not isinstance(p, dict):
                c.note(pw, "must be {position_m: [x, y, z], yaw_deg: a}")
            else:
                c.unknown(p, ("position_m", "yaw_deg"), pw)
                pos = p.get("position_m")
                if (not isinstance(pos, list) or len(pos) != 3 or not all(
                        isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x) for x in pos)):
                    c.note(f"{pw}.position_m", f"must be three numbers [x, y, z] in m, got {pos!r}")
                else:
                    yaw = 0.0
                    if "yaw_deg" in p:
                        y = c.number(p, "yaw_deg", pw, -360, 360)
                        yaw = float(y) if y is not None else 0.0
                    h = math.radians(yaw) / 2
                    placement = (tuple(float(x) for x in pos), (math.cos(h), 0.0, 0.0, math.sin(h)))
        otrial = _trial(c, o.get("trial"), f"{w}.trial", trial)
        osel = _select(c, o.get("select"), f"{w}.select") or copy.deepcopy(select)
        script.objects.append(ObjectSpec(name=nm, mesh_path=mesh_path, bundled=bundled, units=units, scale=scale,
                                         mass_kg=mass, up=up, friction=friction, placement=placement,
                                         trial=otrial, select=osel))
    if c.problems:
        def line_of(p):
            m = re.match(r"^[^:]*:(\d+):", p)
            return int(m.group(1)) if m else 0
        raise ScriptError(sorted(c.problems, key=line_of))
    return script

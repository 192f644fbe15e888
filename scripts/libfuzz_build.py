#!/usr/bin/env python3
"""Build qg_libfuzz (tests/cpp/libfuzz_main.cpp: libFuzzer over the fuzz targets of
tests/cpp/fuzz_targets.hpp) with clang, from the project's own build: the compile flags of
qg_fuzz_readers (compile_commands.json) and its link line (ninja -t commands), with
-fsanitize=fuzzer,address. The readers the targets exercise (the gripper, arm and physics
readers, the mesh header check) are compiled into it again with coverage instrumentation, so that
libFuzzer sees their branches; the rest comes from the project's libraries.

usage: scripts/libfuzz_build.py BUILD_DIR CLANGXX OUT
Exit status 0, or 2 with one line on stderr."""
import json
import shlex
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
INSTRUMENTED = ["plugin/src/gripper/gripper.cpp", "plugin/src/reach/pa10.cpp", "sim/src/physics_config.cpp",
                "plugin/src/mesh/import.cpp"]


def fail(msg):
    print(f"libfuzz_build: {msg}", file=sys.stderr)
    sys.exit(2)


def main():
    if len(sys.argv) != 4:
        fail("usage: scripts/libfuzz_build.py BUILD_DIR CLANGXX OUT")
    build, cxx, out = Path(sys.argv[1]).resolve(), sys.argv[2], Path(sys.argv[3]).resolve()
    try:
        db = json.loads((build / "compile_commands.json").read_text())
    except (OSError, ValueError) as e:
        fail(f"cannot read {build / 'compile_commands.json'}: {e}")
    flags = {}
    for e in db:
        f = str(Path(e["directory"], e["file"]).resolve())
        flags[f] = (shlex.split(e["command"]) if "command" in e else e["arguments"], e["directory"])
    need = [str(ROOT / "tests/cpp/fuzz_readers.cpp")] + [str(ROOT / p) for p in INSTRUMENTED]
    for f in need:
        if f not in flags:
            fail(f"{f} is not in compile_commands.json (build the project first)")
    out.parent.mkdir(parents=True, exist_ok=True)
    objs = []
    for src in need:
        args, cwd = flags[src]
        keep = []
        skip = False
        for a in args[1:]:
            if skip:
                skip = False
                continue
            if a in ("-o", "-c", "-MF", "-MT", "-MQ"):
                skip = True
                continue
            if a in (src, "-MD") or a.startswith("-W") or a.startswith("-O"):
                continue
            keep.append(a)
        real = str(ROOT / "tests/cpp/libfuzz_main.cpp") if src.endswith("fuzz_readers.cpp") else src
        obj = out.parent / (Path(real).stem + ".libfuzz.o")
        cmd = [cxx, *keep, "-O1", "-g", "-fsanitize=fuzzer-no-link,address", "-w", "-c", real, "-o", str(obj)]
        r = subprocess.run(cmd, cwd=cwd, capture_output=True, text=True)
        if r.returncode != 0:
            fail(f"compiling {real} failed:\n{r.stderr[-2000:]}")
        objs.append(str(obj))
    link = subprocess.run(["ninja", "-C", str(build), "-t", "commands", "tests/qg_fuzz_readers"],
                          capture_output=True, text=True)
    line = [ln for ln in link.stdout.splitlines() if " -o tests/qg_fuzz_readers" in ln]
    if link.returncode != 0 or not line:
        fail("cannot find qg_fuzz_readers' link line (ninja -t commands)")
    words = shlex.split(line[-1].replace(": &&", "").replace("&& :", ""))
    libs = [w for w in words[1:] if w.endswith((".so", ".a")) or ".so." in w or w.startswith("-Wl,")]
    cmd = [cxx, "-fsanitize=fuzzer,address", "-pthread", *objs, "-o", str(out), *libs]
    r = subprocess.run(cmd, cwd=build, capture_output=True, text=True)
    if r.returncode != 0:
        fail(f"linking {out} failed:\n{r.stderr[-2000:]}")
    print(f"libfuzz_build: {out} ({len(objs)} instrumented sources)")


if __name__ == "__main__":
    main()

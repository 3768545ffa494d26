#!/usr/bin/env python3
"""Fails if a source file includes a graspose header of a layer it may not depend on.

The layers run one way (docs/architecture.md):
    core -> geometry, camera -> io -> sim, learn -> rl -> pipelines (rigid, cloth, nbv) -> apps
and no pipeline includes another. Run by ctest (test "LayeredIncludes").
"""
import pathlib
import re
import sys

ROOT = pathlib.Path(__file__).resolve().parent.parent
# What each module may include (besides itself).
ALLOWED = {
    "core": set(),
    "geometry": {"core"},
    "camera": {"core", "geometry"},
    "io": {"core", "geometry", "camera"},
    "sim": {"core", "geometry", "camera", "io"},
    "learn": {"core", "geometry", "camera", "io"},
    "rl": {"core", "geometry", "camera", "io", "learn"},
}
SHARED = set(ALLOWED)
PIPELINES = {"rigid", "cloth", "nbv"}
for pipeline in PIPELINES:
    ALLOWED[pipeline] = SHARED
INCLUDE = re.compile(r'#include "graspose/(\w+)/')


def module_of(path):
    parts = path.relative_to(ROOT).parts
    if parts[0] in ("include", "src") and len(parts) > 2:
        return parts[2] if parts[0] == "include" else parts[1]
    return None


def main():
    bad = []
    files = list((ROOT / "include" / "graspose").rglob("*.h")) + list((ROOT / "src").rglob("*"))
    for path in files:
        if path.suffix not in (".h", ".cpp"):
            continue
        module = module_of(path)
        if module not in ALLOWED:
            continue
        for number, line in enumerate(path.read_text().splitlines(), 1):
            match = INCLUDE.match(line)
            if match and match.group(1) != module and match.group(1) not in ALLOWED[module]:
                bad.append(f"{path.relative_to(ROOT)}:{number}: {module} includes {match.group(1)}")
    for line in bad:
        print(line, file=sys.stderr)
    if bad:
        print("check_layers: the includes above run against the layers", file=sys.stderr)
        return 1
    print(f"check_layers: {len(files)} files include only the layers below them")
    return 0


if __name__ == "__main__":
    sys.exit(main())

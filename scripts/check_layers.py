#!/usr/bin/env python3
"""Check that formation's headers and sources respect the layer table (docs/design.md, "Layers and their dependencies").

Why: one CMake target per layer only keeps the layers apart if no file includes a layer it may not
depend on; the compiler does not see that (every layer shares include/), so this script does.
Run by CTest as `layer_dependencies` (cmake/LayerChecks.cmake); `--self-test` checks the checker.

Usage: check_layers.py [ROOT]      scan ROOT (default: this script's parent's parent)
       check_layers.py --self-test build small fake trees in a temporary directory and check them

It scans include/formation/**/*.hpp and src/**/*.cpp (and private headers under src/), and the code that
uses the library: apps/, python/src/, tests/<layer>/ and dds/tests/ (CONSUMERS). It reports, one line per
violation as `path:line: reason`:
  - an #include "formation/<layer>/..." that the including file's layer (or consumer) may not include;
  - an #include of a header private to its layer's target (PRIVATE_TO_TARGET: one that includes a
    generated header, such as Cyclone's message types) from outside that layer;
  - an #include of a header a layer may not see although it may see its layer (FORBIDDEN: the control
    layer's agent never sees a Plan);
  - an #include "formation/X.hpp" without a layer folder (a header left at the top level);
  - an #include "formation/<name>/..." where <name> is not a layer;
  - an #include "formation/..." of a file that does not exist under include/;
  - a header or source that is not in a known layer folder (a test not in tests/<layer>/ or tests/support/).
Only lines whose first token is #include are read: an include inside a /* */ comment or an #if 0 block
is still checked. Exit status: 0 without violations, 1 with, 2 on a usage error.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import posixpath
import re
import sys
import tempfile
from pathlib import Path

# The layer table of docs/design.md: layer -> the other layers it may include. Every layer may
# include its own headers. Order is bottom-up.
_BELOW_IO = ("core", "planning", "drive", "localization", "control", "sim")
LAYERS: dict[str, tuple[str, ...]] = {
    "core": (),
    "planning": ("core",),
    "drive": ("core",),
    "localization": ("core",),
    "control": ("core", "planning", "localization"),
    "sim": ("core", "planning", "drive", "localization", "control"),
    "io": _BELOW_IO + ("record",),  # `formation localize --recording` reads MCAP
    "report": _BELOW_IO + ("io",),
    "record": (),
    "dds": _BELOW_IO + ("io", "report", "record"),
}

_ALL = tuple(LAYERS)

# Headers a layer may not include although it may include their layer: docs/design.md, "an agent never
# sees a Plan".
FORBIDDEN: dict[str, tuple[str, ...]] = {
    "control": ("formation/planning/plan.hpp",),
}

# Layers whose target keeps some of its dependencies' headers private (dds: the Cyclone-generated message
# types). A header of such a layer that includes a header of no project folder ("formation_msgs.h"), or
# a header that does, is private: only the layer's own files and PRIVATE_USERS may include it.
PRIVATE_TO_TARGET = ("dds",)
PRIVATE_USERS = ("dds/tests",)

# The folders of code that uses the library, and the layers each may include. A test sits in the
# folder of the layer it tests and may also use the layers above it up to report for its fixtures
# (scenarios loaded, files written); the DDS tests live with the DDS runtime.
_FIXTURES = ("core", "planning", "drive", "localization", "control", "sim", "io", "report")
CONSUMERS: dict[str, tuple[str, ...]] = {
    "apps": _ALL,
    "python/src": _FIXTURES,  # docs/design.md: the module wraps core to report
    "dds/tests": _ALL,
    "tests": _FIXTURES + ("record",),  # tests/<layer>/: narrowed to the test's own layer below
}
TEST_SUPPORT = "support"  # tests/support/: helpers shared by every layer's tests

HEADER_SUFFIXES = (".hpp", ".h", ".hh", ".hxx", ".ipp", ".inl")
SOURCE_SUFFIXES = (".cpp", ".cc", ".cxx")

# `#include "formation/..."` or `#include <formation/...>`; "formation_msgs.h" and the like do not match.
INCLUDE_RE = re.compile(r'^\s*#\s*include\s*([<"])(formation/[^">]*)[">]')
# `#include "name.h"` of no folder: a generated header found through a target's include directories.
GENERATED_RE = re.compile(r'^\s*#\s*include\s*"([^"/]+\.h)"')


def may_include(layer: str, other: str) -> bool:
    return other == layer or other in LAYERS[layer]


def _known_layers() -> str:
    return ", ".join(LAYERS)


def _sources(folder: Path, suffixes: tuple[str, ...]) -> list[Path]:
    if not folder.is_dir():
        return []
    return [path for path in folder.rglob("*")
            if path.is_file() and path.suffix in suffixes and "node_modules" not in path.parts]


def _files(root: Path) -> list[tuple[Path, str]]:
    """The files to check, with the folder they sit in: "include/formation", "src" or a CONSUMERS key."""
    found: list[tuple[Path, str]] = []
    for path in _sources(root / "include" / "formation", HEADER_SUFFIXES):
        found.append((path, "include/formation"))
    for path in _sources(root / "src", SOURCE_SUFFIXES + HEADER_SUFFIXES):
        found.append((path, "src"))
    for consumer in CONSUMERS:
        for path in _sources(root / consumer, SOURCE_SUFFIXES + HEADER_SUFFIXES):
            found.append((path, consumer))
    return sorted(found)


def _private_headers(root: Path) -> set[str]:
    """The headers ("formation/dds/messages.hpp") private to their layer's target (PRIVATE_TO_TARGET)."""
    includes: dict[str, set[str]] = {}
    private: set[str] = set()
    for layer in PRIVATE_TO_TARGET:
        for path in _sources(root / "include" / "formation" / layer, HEADER_SUFFIXES):
            spelled = path.relative_to(root / "include").as_posix()
            includes[spelled] = set()
            for line in path.read_text(encoding="utf-8", errors="replace").splitlines():
                if GENERATED_RE.match(line):
                    private.add(spelled)
                elif match := INCLUDE_RE.match(line):
                    includes[spelled].add(posixpath.normpath(match.group(2)))
    grown = True
    while grown:
        grown = False
        for header, included in includes.items():
            if header not in private and included & private:
                private.add(header)
                grown = True
    return private


def _owner(base: str, parts: tuple[str, ...]) -> tuple[str | None, tuple[str, ...] | None, str | None]:
    """The layer a file belongs to (None for a consumer), the layers it may include (None: its layer's),
    and why it is misplaced (None when it is not)."""
    if base in ("include/formation", "src"):
        if len(parts) == 1:
            return None, (), f"not in a layer folder: move it to {base}/<layer>/ (layers: {_known_layers()})"
        if parts[0] not in LAYERS:
            return None, (), f"{parts[0]} is not a layer folder (layers: {_known_layers()})"
        return parts[0], None, None
    if base != "tests":
        return None, CONSUMERS[base], None
    if len(parts) == 1 or (parts[0] not in LAYERS and parts[0] != TEST_SUPPORT):
        return None, (), (f"a test not in tests/<layer>/ or tests/{TEST_SUPPORT}/ "
                          f"(layers: {_known_layers()})")
    own = () if parts[0] == TEST_SUPPORT else (parts[0],)
    return None, CONSUMERS["tests"] + own, None


def check(root: Path) -> tuple[list[str], int]:
    """The violations under `root`, one `path:line: reason` string each, and the number of files read."""
    violations: list[str] = []
    checked = 0
    private = _private_headers(root)
    for path, base in _files(root):
        rel = path.relative_to(root).as_posix()
        parts = path.relative_to(root / base).parts
        layer, allowed, misplaced = _owner(base, parts)
        if misplaced:
            violations.append(f"{rel}:1: {misplaced}")
        who = layer if layer is not None else base if base != "tests" else f"tests/{parts[0]}"
        may_see_private = (layer in PRIVATE_TO_TARGET) or base in PRIVATE_USERS
        try:
            text = path.read_text(encoding="utf-8", errors="replace")
        except OSError as error:  # e.g. moved away while the tree is being reorganised
            violations.append(f"{rel}:1: cannot be read: {error.strerror}")
            continue
        checked += 1
        for number, line in enumerate(text.splitlines(), start=1):
            match = INCLUDE_RE.match(line)
            if not match:
                continue
            spelled = match.group(2)
            target = posixpath.normpath(spelled)
            pieces = target.split("/")
            if not target.startswith("formation/") or len(pieces) < 2:
                violations.append(f"{rel}:{number}: {spelled} leaves include/formation/")
                continue
            if len(pieces) == 2:
                violations.append(f"{rel}:{number}: {spelled} has no layer folder: spell it "
                                  f"formation/<layer>/{pieces[1]}")
                continue
            target_layer = pieces[1]
            if target_layer not in LAYERS:
                violations.append(f"{rel}:{number}: {spelled}: {target_layer} is not a layer "
                                  f"(layers: {_known_layers()})")
                continue
            if layer is not None and not may_include(layer, target_layer):
                violations.append(f"{rel}:{number}: {layer} may not include {spelled}")
            elif allowed is not None and not misplaced and target_layer not in allowed:
                violations.append(f"{rel}:{number}: {who} may not include {spelled}")
            elif layer is not None and target in FORBIDDEN.get(layer, ()):
                violations.append(f"{rel}:{number}: {layer} may not include {spelled}")
            elif target in private and not may_see_private:
                violations.append(f"{rel}:{number}: {who} may not include {spelled}, private to the "
                                  f"{target_layer} target (it includes generated headers)")
            if not (root / "include" / target).is_file():
                violations.append(f"{rel}:{number}: {spelled} does not exist (no include/{target})")
    return violations, checked


def run(root: Path) -> int:
    if not (root / "include" / "formation").is_dir():
        print(f"check_layers: {root} has no include/formation/", file=sys.stderr)
        return 2
    violations, checked = check(root)
    for violation in violations:
        print(violation)
    print(f"check_layers: {checked} files, {len(violations)} violations")
    return 1 if violations else 0


# ----------------------------------------------------------------------------------------------------
# --self-test


def _check_table() -> list[str]:
    """The layer table names only layers, and its graph has no cycle (a layer below may not see above)."""
    problems = []
    for layer, others in LAYERS.items():
        for other in others:
            if other not in LAYERS:
                problems.append(f"layer table: {layer} may include unknown layer {other}")
    state: dict[str, int] = {}

    def visit(layer: str, trail: list[str]) -> None:
        if state.get(layer) == 2:
            return
        if state.get(layer) == 1:
            problems.append("layer table: cycle " + " -> ".join(trail + [layer]))
            return
        state[layer] = 1
        for other in LAYERS[layer]:
            if other in LAYERS and other != layer:
                visit(other, trail + [layer])
        state[layer] = 2

    for layer in LAYERS:
        visit(layer, [])
    return problems


def _write(root: Path, rel: str, lines: list[str]) -> None:
    path = root / rel
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")


def _valid_tree(root: Path) -> None:
    """A tree that respects every rule, exercising each allowed edge kind once."""
    inc = "include/formation"
    _write(root, f"{inc}/core/angles.hpp", ["#pragma once"])
    _write(root, f"{inc}/core/kinematics.hpp", ["#pragma once", '#include "formation/core/angles.hpp"'])
    _write(root, f"{inc}/planning/path.hpp", ["#pragma once", "#include <vector>",
                                              '#include "formation/core/kinematics.hpp"'])
    _write(root, f"{inc}/drive/motor.hpp", ["#pragma once", '#include "formation/core/angles.hpp"'])
    _write(root, f"{inc}/localization/uwb.hpp", ["#pragma once", '#include "formation/core/angles.hpp"'])
    _write(root, f"{inc}/control/tracking.hpp", ["#pragma once", '#include "formation/planning/path.hpp"',
                                                 '#include "formation/localization/uwb.hpp"'])
    _write(root, f"{inc}/sim/world.hpp", ["#pragma once", '#include "formation/control/tracking.hpp"',
                                          '#include "formation/drive/motor.hpp"'])
    _write(root, f"{inc}/io/plan_output.hpp", ["#pragma once", '#include "formation/sim/world.hpp"'])
    _write(root, f"{inc}/report/report.hpp", ["#pragma once", '#include "formation/io/plan_output.hpp"'])
    _write(root, f"{inc}/dds/nodes.hpp", ["#pragma once", '#include "formation/report/report.hpp"',
                                          '#include "formation_msgs.h"'])
    _write(root, f"{inc}/planning/detail/segment.hpp", ["#pragma once",
                                                        '#include "formation/planning/path.hpp"'])
    _write(root, "src/planning/path.cpp", [
        '#include "formation/planning/path.hpp"',
        "",
        '#include "path_private.hpp"',
        "# include <formation/core/angles.hpp>",
        '// #include "formation/control/tracking.hpp" is a comment, not an include',
        'static const char* text = "#include \\"formation/sim/world.hpp\\"";',
    ])
    _write(root, "src/planning/path_private.hpp", ["#pragma once", '#include "formation/core/angles.hpp"'])
    _write(root, "src/dds/robot_node.cpp", ['#include "formation/dds/nodes.hpp"',
                                            '#include "formation/sim/world.hpp"'])
    # The library's users; nodes.hpp includes a generated header, so it is private to the dds target.
    _write(root, f"{inc}/dds/cli.hpp", ["#pragma once", '#include "formation/sim/world.hpp"'])
    _write(root, "apps/main.cpp", ['#include "formation/report/report.hpp"', '#include "formation/dds/cli.hpp"'])
    _write(root, "python/src/module.cpp", ['#include "formation/io/plan_output.hpp"', '#include "local.hpp"'])
    _write(root, "tests/planning/test_path.cpp", ['#include "formation/planning/path.hpp"',
                                                  '#include "formation/io/plan_output.hpp"'])
    _write(root, "tests/support/helper.hpp", ["#pragma once", '#include "formation/core/angles.hpp"'])
    _write(root, "dds/tests/test_nodes.cpp", ['#include "formation/dds/nodes.hpp"'])
    # Not scanned: neither a header nor a source.
    _write(root, f"{inc}/README.md", ['#include "formation/old.hpp"'])
    _write(root, "src/CMakeLists.txt", ['#include "formation/old.hpp"'])


VALID_FILES = 20  # the C++ files of _valid_tree


def _case_valid(root: Path) -> tuple[list[str], int]:
    return [], VALID_FILES


def _case_planning_includes_control(root: Path) -> tuple[list[str], int]:
    _write(root, "include/formation/planning/path.hpp", [
        "#pragma once", '#include "formation/core/kinematics.hpp"', '#include "formation/control/tracking.hpp"'])
    return ["include/formation/planning/path.hpp:3: planning may not include formation/control/tracking.hpp"], \
        VALID_FILES


def _case_core_includes_planning_source(root: Path) -> tuple[list[str], int]:
    _write(root, "src/core/angles.cpp", ['#include "formation/core/angles.hpp"', "",
                                         '#include <formation/planning/path.hpp>'])
    return ["src/core/angles.cpp:3: core may not include formation/planning/path.hpp"], VALID_FILES + 1


def _case_top_level_header(root: Path) -> tuple[list[str], int]:
    _write(root, "include/formation/old.hpp", ["#pragma once"])
    _write(root, "src/sim/world.cpp", ['#include "formation/sim/world.hpp"', '#include "formation/old.hpp"'])
    return ["include/formation/old.hpp:1: not in a layer folder",
            "src/sim/world.cpp:2: formation/old.hpp has no layer folder"], VALID_FILES + 2


def _case_top_level_source(root: Path) -> tuple[list[str], int]:
    _write(root, "src/motor.cpp", ['#include "formation/drive/motor.hpp"'])
    return ["src/motor.cpp:1: not in a layer folder"], VALID_FILES + 1


def _case_unknown_layer(root: Path) -> tuple[list[str], int]:
    _write(root, "include/formation/misc/util.hpp", ["#pragma once"])
    _write(root, "src/drive/motor.cpp", ['#include "formation/drive/motor.hpp"',
                                         '#include "formation/misc/util.hpp"'])
    return ["include/formation/misc/util.hpp:1: misc is not a layer folder",
            "src/drive/motor.cpp:2: formation/misc/util.hpp: misc is not a layer"], VALID_FILES + 2


def _case_missing_include(root: Path) -> tuple[list[str], int]:
    _write(root, "src/planning/plan.cpp", ['#include "formation/planning/plan.hpp"'])
    return ["src/planning/plan.cpp:1: formation/planning/plan.hpp does not exist"], VALID_FILES + 1


def _case_escaping_include(root: Path) -> tuple[list[str], int]:
    _write(root, "src/core/angles.cpp", ['#include "formation/core/../../secret.hpp"'])
    return ["src/core/angles.cpp:1: formation/core/../../secret.hpp leaves include/formation/"], VALID_FILES + 1


def _case_app_includes_private_header(root: Path) -> tuple[list[str], int]:
    _write(root, "apps/main.cpp", ['#include "formation/report/report.hpp"', '#include "formation/dds/nodes.hpp"'])
    return ["apps/main.cpp:2: apps may not include formation/dds/nodes.hpp, private to the dds target"], VALID_FILES


def _case_header_including_private_header_is_private(root: Path) -> tuple[list[str], int]:
    _write(root, "include/formation/dds/cli.hpp", ["#pragma once", '#include "formation/dds/nodes.hpp"'])
    return ["apps/main.cpp:2: apps may not include formation/dds/cli.hpp, private to the dds target"], VALID_FILES


def _case_python_includes_dds(root: Path) -> tuple[list[str], int]:
    _write(root, "python/src/module.cpp", ['#include "formation/io/plan_output.hpp"', '#include "formation/dds/cli.hpp"'])
    return ["python/src/module.cpp:2: python/src may not include formation/dds/cli.hpp"], VALID_FILES


def _case_test_includes_dds(root: Path) -> tuple[list[str], int]:
    _write(root, "tests/planning/test_path.cpp", ['#include "formation/planning/path.hpp"',
                                                  '#include "formation/dds/cli.hpp"'])
    return ["tests/planning/test_path.cpp:2: tests/planning may not include formation/dds/cli.hpp"], VALID_FILES


def _case_test_outside_a_layer_folder(root: Path) -> tuple[list[str], int]:
    _write(root, "tests/test_loose.cpp", ['#include "formation/core/angles.hpp"'])
    return ["tests/test_loose.cpp:1: a test not in tests/<layer>/"], VALID_FILES + 1


def _case_control_includes_plan(root: Path) -> tuple[list[str], int]:
    _write(root, "include/formation/planning/plan.hpp", ["#pragma once", '#include "formation/planning/path.hpp"'])
    _write(root, "src/control/agent.cpp", ['#include "formation/control/tracking.hpp"',
                                           '#include "formation/planning/plan.hpp"'])
    return ["src/control/agent.cpp:2: control may not include formation/planning/plan.hpp"], VALID_FILES + 2


CASES = [
    ("a valid tree is accepted", _case_valid),
    ("a planning header including a control header", _case_planning_includes_control),
    ("a core source including a planning header (angle brackets)", _case_core_includes_planning_source),
    ("a top-level header and an include of it", _case_top_level_header),
    ("a source at the top of src/", _case_top_level_source),
    ("a folder that is not a layer", _case_unknown_layer),
    ("an include of a file that does not exist", _case_missing_include),
    ("an include that leaves include/formation/", _case_escaping_include),
    ("an app including a header private to the dds target", _case_app_includes_private_header),
    ("a header including a private header is private too", _case_header_including_private_header_is_private),
    ("the Python module including dds", _case_python_includes_dds),
    ("a planning test including dds", _case_test_includes_dds),
    ("a test outside tests/<layer>/", _case_test_outside_a_layer_folder),
    ("the control layer including the Plan", _case_control_includes_plan),
]


def self_test() -> int:
    failures = _check_table()
    for problem in failures:
        print(f"self-test: FAIL {problem}")
    for name, case in CASES:
        with tempfile.TemporaryDirectory(prefix="check_layers_") as directory:
            root = Path(directory)
            _valid_tree(root)
            expected, expected_files = case(root)
            output = io.StringIO()
            with contextlib.redirect_stdout(output):
                status = run(root)
            lines = output.getvalue().splitlines()
            problems = []
            want_status = 1 if expected else 0
            if status != want_status:
                problems.append(f"exit status {status}, expected {want_status}")
            summary = f"check_layers: {expected_files} files, {len(expected)} violations"
            if not lines or lines[-1] != summary:
                problems.append(f"summary {lines[-1] if lines else '(none)'!r}, expected {summary!r}")
            reported = lines[:-1]
            if len(reported) != len(expected):
                problems.append(f"{len(reported)} violations reported, expected {len(expected)}")
            for want in expected:
                if not any(line.startswith(want) for line in reported):
                    problems.append(f"missing violation {want!r}")
            for line in reported:
                if not re.match(r"^[^:]+:\d+: \S", line):
                    problems.append(f"malformed line {line!r}")
            if problems:
                failures.append(name)
                print(f"self-test: FAIL {name}")
                for problem in problems:
                    print(f"    {problem}")
                for line in lines:
                    print(f"    | {line}")
            else:
                print(f"self-test: ok   {name}")
    if failures:
        print(f"check_layers --self-test: {len(failures)} failed")
        return 1
    print(f"check_layers --self-test: {len(CASES)} cases passed")
    return 0


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description="Check formation's include layering (docs/design.md).")
    parser.add_argument("root", nargs="?", type=Path, default=Path(__file__).resolve().parent.parent,
                        help="the repository root (default: %(default)s)")
    parser.add_argument("--self-test", action="store_true", help="check the checker on fake trees")
    args = parser.parse_args(argv)
    if args.self_test:
        return self_test()
    return run(args.root.resolve())


if __name__ == "__main__":
    sys.exit(main())

#!/usr/bin/env python3
"""Checks that tandem's #include lines run only down the layers (docs/architecture.md, README).

The library's folders under include/tandem/ and src/ are layers. A file may include headers of
its own layer and of the layers it builds on (ALLOWED below); nothing else of tandem. apps/ may
include anything and are not scanned; test/ may include anything, but its folders must mirror
src/ (one folder per layer, plus apps/, bench/ and fuzz/).

Usage: check-layers.py [ROOT]     (ROOT: the repository, default: this script's parent folder)
       check-layers.py --self-test
Exit status 0 when the tree is clean, 1 with one line per forbidden include
("<file>:<line>: <layer> may not include <layer> (<header>)"). Python 3 standard library only.
"""

import pathlib
import re
import sys
import tempfile

# The layers, lowest first, and what each may include besides itself. learn (GPMP) and io (the
# readers of outside inputs) sit side by side on gp; eval is the research harness built as a
# separate static library (tandem_eval), which no library layer may include.
ORDER = ["core", "gp", "learn", "io", "filter", "model", "recognise", "validate", "runtime",
         "transport", "c_api"]
ALLOWED = {
    "core": set(),
    "gp": {"core"},
    "learn": {"core", "gp"},
    "io": {"core", "gp", "lcmtypes"},
    "filter": {"core", "gp", "learn", "io"},
    "model": {"core", "gp", "learn", "io", "filter"},
    "recognise": {"core", "gp", "learn", "io", "filter", "model"},
    "validate": {"core", "gp", "learn", "io", "filter", "model", "recognise"},
    "runtime": {"core", "gp", "learn", "io", "filter", "model", "recognise", "validate"},
    "transport": {"core", "gp", "learn", "io", "filter", "model", "recognise", "validate", "runtime",
                  "lcmtypes"},
    "c_api": {"core", "gp", "learn", "io", "filter", "model", "recognise", "validate", "runtime",
              "transport", "lcmtypes"},
    "eval": {"core", "gp", "learn", "io", "filter", "model", "recognise"},
}
# Single headers a layer may include outside ALLOWED, each with its reason.
ALLOWED_HEADERS = {
    # GPMP is fitted to recorded demonstrations: the data type the io readers return.
    ("learn", "tandem/io/demonstration.hpp"),
}
# External headers that the public headers of a layer must not reach, through any chain of
# tandem headers: the real-time core's headers stay free of JSON and of the LCM I/O library.
FORBIDDEN_REACH = {
    "runtime": ["nlohmann/json.hpp", "lcm/lcm.h", "lcm/lcm-cpp.hpp"],
}
TEST_EXTRA_FOLDERS = {"apps", "bench", "fuzz"}

INCLUDE = re.compile(r'^\s*#\s*include\s*([<"])([^>"]+)[>"]')
LCMTYPE = re.compile(r"^tandem/[a-z0-9_]+_t\.hpp$")
SOURCES = (".hpp", ".h", ".cpp", ".c", ".hxx", ".inl")


def layer_of_header(name):
    """The layer of an include name "tandem/<layer>/...", "lcmtypes", or None (not tandem's)."""
    if LCMTYPE.match(name):
        return "lcmtypes"
    if name == "tandem/tandem.h":
        return "c_api"
    parts = name.split("/")
    if len(parts) >= 3 and parts[0] == "tandem":
        return parts[1]
    return None


def layer_of_file(root, path):
    rel = path.relative_to(root).parts
    if rel[0] == "include" and len(rel) >= 3 and rel[1] == "tandem":
        return "c_api" if rel[2] == "tandem.h" else rel[2]
    if rel[0] == "src" and len(rel) >= 3:
        return rel[1]
    return None


def includes(path):
    with open(path, encoding="utf-8", errors="replace") as f:
        for number, line in enumerate(f, 1):
            m = INCLUDE.match(line)
            if m:
                yield number, m.group(1), m.group(2)


def check(root):
    root = pathlib.Path(root).resolve()
    problems = []
    known = set(ALLOWED)
    files = [p for d in ("include", "src") for p in sorted((root / d).rglob("*"))
             if p.is_file() and p.suffix in SOURCES]
    for p in files:
        rel = p.relative_to(root)
        layer = layer_of_file(root, p)
        if layer not in known:
            problems.append(f"{rel}: not in a layer folder (known layers: {', '.join(ORDER + ['eval'])})")
            continue
        for number, kind, name in includes(p):
            target = layer_of_header(name)
            if target is None and kind == '"':  # a private header next to the file (src/filter/*.hpp)
                local = (p.parent / name).resolve()
                if local.is_file() and root in local.parents:
                    target = layer_of_file(root, local)
            if target is None or target == layer:
                continue
            if target not in known and target != "lcmtypes":
                problems.append(f"{rel}:{number}: includes {name} of an unknown layer '{target}'")
            elif target not in ALLOWED[layer] and (layer, name) not in ALLOWED_HEADERS:
                problems.append(f"{rel}:{number}: {layer} may not include {target} ({name}); "
                                f"{layer} may include: {', '.join(sorted(ALLOWED[layer])) or 'nothing else'}")
    problems += check_reach(root)
    problems += check_test_mirror(root)
    return problems


def check_reach(root):
    """FORBIDDEN_REACH: follow the tandem includes of each public header of the layer."""
    problems = []
    inc = root / "include"
    for layer, banned in FORBIDDEN_REACH.items():
        for h in sorted((inc / "tandem" / layer).glob("*.hpp")):
            seen, stack = set(), [(h, [str(h.relative_to(inc))])]
            while stack:
                p, chain = stack.pop()
                if p in seen:
                    continue
                seen.add(p)
                for _, _, name in includes(p):
                    if name in banned:
                        problems.append(f"{h.relative_to(root)}: the {layer} header reaches <{name}> through "
                                        + " -> ".join(chain))
                    elif (inc / name).is_file():
                        stack.append((inc / name, chain + [name]))
    return problems


def check_test_mirror(root):
    test = root / "test"
    if not test.is_dir():
        return []
    src_layers = {d.name for d in (root / "src").iterdir() if d.is_dir()}
    return [f"test/{d.name}/: no src/{d.name}/ (test/ mirrors src/; extra folders: "
            f"{', '.join(sorted(TEST_EXTRA_FOLDERS))})"
            for d in sorted(test.iterdir())
            if d.is_dir() and d.name not in src_layers and d.name not in TEST_EXTRA_FOLDERS]


def self_test():
    """The check finds a back-edge, an unknown folder, a reached JSON header and a bad test folder,
    and passes a clean tree."""
    scratch = tempfile.TemporaryDirectory(prefix="check-layers-")
    trees = iter(range(1 << 30))

    def tree(files):
        d = pathlib.Path(scratch.name) / str(next(trees))
        for name, text in files.items():
            (d / name).parent.mkdir(parents=True, exist_ok=True)
            (d / name).write_text(text)
        return d

    clean = {
        "include/tandem/core/error.hpp": "#pragma once\n#include <string>\n",
        "include/tandem/io/demonstration.hpp": '#include "tandem/core/error.hpp"\n',
        "include/tandem/learn/gpmp.hpp": '#include "tandem/io/demonstration.hpp"\n',
        "include/tandem/model/bundle.hpp": '#include "tandem/learn/gpmp.hpp"\n',
        "include/tandem/runtime/loop.hpp": '#include "tandem/model/bundle.hpp"\n',
        "src/model/bundle.cpp": '#include "tandem/model/bundle.hpp"\n#include <nlohmann/json.hpp>\n',
        "src/filter/private.hpp": "#pragma once\n",
        "src/filter/gp_adf.cpp": '#include "private.hpp"\n#include "tandem/io/demonstration.hpp"\n',
        "test/model/test_bundle.cpp": '#include "tandem/runtime/loop.hpp"\n',
        "test/fuzz/fuzz.cpp": "",
    }
    failures = []
    if check(tree(clean)):
        failures.append(f"clean tree flagged: {check(tree(clean))}")
    bad = [
        ({"src/model/bundle.cpp": '#include "tandem/recognise/x.hpp"\n'}, "model may not include recognise"),
        ({"src/io/lcm_log.cpp": '#include "tandem/transport/message_decode.hpp"\n'},
         "io may not include transport"),
        ({"src/learn/gpmp.cpp": '#include "tandem/io/lcm_log.hpp"\n'}, "learn may not include io"),
        ({"src/model/x.cpp": '#include "tandem/eval/evaluation.hpp"\n'}, "model may not include eval"),
        ({"src/model/x.cpp": '  #  include <tandem/c_api/x.hpp>\n'}, "model may not include c_api"),
        ({"src/filter/x.cpp": '#include "../model/y.hpp"\n', "src/model/y.hpp": ""},
         "filter may not include model"),
        ({"src/stuff/x.cpp": ""}, "not in a layer folder"),
        ({"include/tandem/model/bundle.hpp": "#include <nlohmann/json.hpp>\n"},
         "reaches <nlohmann/json.hpp> through tandem/runtime/loop.hpp -> tandem/model/bundle.hpp"),
        ({"test/misc/test_x.cpp": ""}, "test/misc/: no src/misc/"),
    ]
    for extra, expected in bad:
        problems = check(tree({**clean, **extra}))
        if not any(expected in p for p in problems):
            failures.append(f"expected '{expected}' for {extra}, got {problems}")
    scratch.cleanup()
    if failures:
        print("check-layers self-test FAILED:\n  " + "\n  ".join(failures), file=sys.stderr)
        return 1
    print(f"check-layers self-test: {len(bad)} back-edges found, clean tree passed")
    return 0


def main(argv):
    if argv[1:] == ["--self-test"]:
        return self_test()
    root = pathlib.Path(argv[1]) if len(argv) > 1 else pathlib.Path(__file__).resolve().parent.parent
    problems = check(root)
    for p in problems:
        print(p, file=sys.stderr)
    if problems:
        print(f"check-layers: {len(problems)} include(s) against the layers (table in scripts/check-layers.py)",
              file=sys.stderr)
        return 1
    print("check-layers: every #include of include/ and src/ runs down the layers")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))

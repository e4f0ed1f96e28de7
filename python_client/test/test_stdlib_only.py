"""tandem_client imports nothing outside the Python standard library."""

import ast
import pathlib
import sys
import unittest

PKG = pathlib.Path(__file__).resolve().parent.parent / "tandem_client"

# sys.stdlib_module_names exists from Python 3.10; for 3.9 the modules tandem_client may use.
STDLIB = set(getattr(sys, "stdlib_module_names", ())) or {
    "argparse", "ast", "csv", "io", "json", "logging", "math", "os", "pathlib", "select",
    "socket", "struct", "sys", "time", "xml", "collections", "dataclasses", "typing", "ctypes",
    "threading", "statistics", "enum", "functools", "itertools", "re", "errno", "datetime",
    "mmap", "urllib"}

# lcm-gen 1.3.1's Python output starts with
#     try: import cStringIO.StringIO as BytesIO
#     except ImportError: from io import BytesIO
# a Python 2 branch that always fails on Python 3 and falls back to the standard library. Only
# this module name, only inside such a try whose handler catches ImportError, and only in the
# generated msgs/ folder, is accepted.
PY2_FALLBACKS = {"cStringIO"}


def _py2_fallback_nodes(tree):
    ok = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Try) and any(
                isinstance(h.type, ast.Name) and h.type.id == "ImportError" for h in node.handlers):
            for stmt in node.body:
                if isinstance(stmt, ast.Import) and all(a.name.split(".")[0] in PY2_FALLBACKS for a in stmt.names):
                    ok.add(id(stmt))
    return ok


def bad_imports(source, filename, generated=False):
    """(filename, module) for every import of a module outside the standard library."""
    tree = ast.parse(source, filename=filename)
    allowed = _py2_fallback_nodes(tree) if generated else set()
    bad = []
    for node in ast.walk(tree):
        names = []
        if isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom) and node.level == 0:
            names = [node.module]
        if id(node) in allowed:
            continue
        for n in names:
            top = n.split(".")[0]
            if not (top in STDLIB or top == "tandem_client"):
                bad.append((filename, n))
    return bad


class StdlibOnly(unittest.TestCase):
    def test_every_import_is_stdlib_or_own(self):
        files = sorted(PKG.rglob("*.py"))
        self.assertGreater(len(files), 15)
        for f in files:
            generated = "msgs" in f.relative_to(PKG).parts
            bad = bad_imports(f.read_text(encoding="utf-8"), str(f), generated)
            self.assertEqual(bad, [], "imports outside the standard library")

    def test_scanner_catches_a_third_party_import(self):
        self.assertEqual(bad_imports("import numpy\n", "x.py"), [("x.py", "numpy")])
        self.assertEqual(bad_imports("from lcm import LCM\n", "x.py"), [("x.py", "lcm")])
        # the Python 2 fallback is accepted only in generated code and only for cStringIO
        py2 = "try:\n    import cStringIO.StringIO as BytesIO\nexcept ImportError:\n    from io import BytesIO\n"
        self.assertEqual(bad_imports(py2, "g.py", generated=True), [])
        self.assertEqual(len(bad_imports(py2, "x.py")), 1)
        opt = "try:\n    import numpy\nexcept ImportError:\n    numpy = None\n"
        self.assertEqual(bad_imports(opt, "g.py", generated=True), [("g.py", "numpy")])


if __name__ == "__main__":
    unittest.main()

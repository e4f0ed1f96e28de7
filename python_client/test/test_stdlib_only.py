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
    "threading", "statistics", "enum", "functools", "itertools", "re", "errno", "datetime"}


class StdlibOnly(unittest.TestCase):
    def test_every_import_is_stdlib_or_own(self):
        files = sorted(PKG.rglob("*.py"))
        self.assertTrue(files)
        for f in files:
            tree = ast.parse(f.read_text(encoding="utf-8"), filename=str(f))
            for node in ast.walk(tree):
                names = []
                if isinstance(node, ast.Import):
                    names = [a.name for a in node.names]
                elif isinstance(node, ast.ImportFrom) and node.level == 0:
                    names = [node.module]
                for n in names:
                    top = n.split(".")[0]
                    self.assertTrue(top in STDLIB or top == "tandem_client",
                                    "%s imports %s, which is not in the standard library" % (f.name, n))

    def test_scanner_catches_a_third_party_import(self):
        tree = ast.parse("import numpy\n")
        top = tree.body[0].names[0].name
        self.assertNotIn(top, STDLIB)


if __name__ == "__main__":
    unittest.main()

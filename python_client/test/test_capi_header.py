"""tandem_client.capi covers include/tandem/tandem.h completely, read from the header itself so
that a function added to the C API cannot be forgotten: every function declared there has an
entry in capi._SIGNATURES with the header's return and parameter types mapped to ctypes (C
`long` = c_long), none more, and is called by the module; the two structs' fields are the
header's in order and type; the status and target codes and TANDEM_ABI_VERSION /
TANDEM_PREVIEW_MAX are the header's values. With the library loaded, every function carries
those argtypes/restype. A library of another ABI is refused with a clear CApiError."""

import ctypes
import inspect
import pathlib
import re
import tempfile
import unittest
from unittest import mock

from tandem_client import capi

HEADER = pathlib.Path(__file__).resolve().parents[2] / "include" / "tandem" / "tandem.h"


def _header_text(test):
    if not HEADER.is_file():
        test.skipTest("%s not found (the source tree's header is needed)" % HEADER)
    text = HEADER.read_text()
    text = re.sub(r"/\*.*?\*/", " ", text, flags=re.S)      # comments: their prose names functions too
    return re.sub(r"//[^\n]*", " ", text)


def header_functions(text):
    """{name: (return type, [parameter types])} of every `tandem_…(` declaration."""
    out = {}
    text = re.sub(r"(?m)^\s*#[^\n]*", " ", text)                # preprocessor lines
    for m in re.finditer(r"([A-Za-z_][\w\s\*]*?)\b(tandem_[a-z_]+)\s*\(([^)]*)\)\s*;", text):
        ret, name, params = " ".join(m.group(1).split()), m.group(2), m.group(3)
        types = []
        for p in params.split(","):
            p = " ".join(p.replace("*", " * ").split())
            if p in ("void", ""):
                continue
            words = p.split(" ")
            types.append(" ".join(words[:-1]))            # drop the parameter's name
        out[name] = (ret, types)
    return out


def header_structs(text):
    """{struct name: [(field type, field name)]} of the typedef'd structs with a body."""
    out = {}
    for m in re.finditer(r"typedef\s+struct\s+(\w+)\s*\{([^}]*)\}\s*(\w+)\s*;", text):
        out[m.group(1)] = [(f.group(1), f.group(2)) for f in re.finditer(r"(\w+)\s+(\w+)\s*;", m.group(2))]
    return out


def header_constants(text):
    consts = {m.group(1): int(m.group(2)) for m in re.finditer(r"\b(TANDEM_\w+)\s*=\s*(-?\d+)", text)}
    consts.update({m.group(1): int(m.group(2)) for m in re.finditer(r"#define\s+(TANDEM_\w+)\s+(-?\d+)", text)})
    return consts


_SCALARS = {"int": ctypes.c_int, "long": ctypes.c_long, "double": ctypes.c_double}
_STRUCTS = {"tandem_step_info": capi.StepInfoStruct, "tandem_tracker_counts": capi.TrackerCountsStruct}


def ctype_of(c_type):
    """The ctypes type capi must use for a C type of the header (None for void)."""
    t = " ".join(w for w in c_type.replace("*", " * ").split() if w != "const")
    stars = t.count("*")
    base = t.replace("*", "").strip()
    if base == "void" and stars == 0:
        return None
    if base == "char" and stars == 1:
        return ctypes.c_char_p
    if base in _STRUCTS:
        assert stars == 1, c_type
        return ctypes.POINTER(_STRUCTS[base])
    if base.startswith("tandem_"):                        # opaque handles, and handle outputs
        return ctypes.c_void_p if stars == 1 else ctypes.POINTER(ctypes.c_void_p)
    scalar = _SCALARS[base]
    return scalar if stars == 0 else ctypes.POINTER(scalar)


def _name(t):
    return "void" if t is None else getattr(t, "__name__", repr(t))


class HeaderCoverage(unittest.TestCase):
    def test_every_header_function_is_declared_with_the_header_types(self):
        funcs = header_functions(_header_text(self))
        self.assertGreaterEqual(len(funcs), 45, "the header parser found too few functions: %s" % sorted(funcs))
        missing = sorted(set(funcs) - set(capi._SIGNATURES))
        extra = sorted(set(capi._SIGNATURES) - set(funcs))
        self.assertEqual(missing, [], "functions of tandem.h not declared in capi._SIGNATURES")
        self.assertEqual(extra, [], "capi._SIGNATURES declares functions tandem.h does not have")
        wrong = []
        for name, (ret, params) in funcs.items():
            want = (ctype_of(ret), [ctype_of(p) for p in params])
            have = capi._SIGNATURES[name]
            if have[0] is not want[0] or list(have[1]) != want[1]:
                wrong.append("%s: header %s(%s), capi %s(%s)" % (
                    name, _name(want[0]), ", ".join(map(_name, want[1])), _name(have[0]),
                    ", ".join(map(_name, have[1]))))
        self.assertEqual(wrong, [])
        print("capi: %d functions of tandem.h declared with the header's types" % len(funcs))

    def test_every_function_is_called_by_the_module(self):
        funcs = header_functions(_header_text(self))
        source = inspect.getsource(capi)
        body = source.split("_SIGNATURES = {", 1)[1].split("\n}\n", 1)[1]   # outside the table
        # a call, or a destructor named by its class (_Handle.close calls it)
        unused = [n for n in sorted(funcs) if not re.search(r'\b%s\(|_destroy = "%s"' % (n, n), body)]
        self.assertEqual(unused, [], "declared but no wrapper calls them")

    def test_structs_match_the_header(self):
        structs = header_structs(_header_text(self))
        self.assertEqual(sorted(structs), sorted(_STRUCTS))
        for cname, py in _STRUCTS.items():
            want = [(name, _SCALARS[t]) for t, name in structs[cname]]
            self.assertEqual([(n, t) for n, t in py._fields_], want, cname)
        self.assertEqual(list(capi.StepInfo._fields), [n for _, n in structs["tandem_step_info"]])

    def test_constants_match_the_header(self):
        consts = header_constants(_header_text(self))
        for name in ("TANDEM_OK", "TANDEM_GATED", "TANDEM_STALE", "TANDEM_E_INVALID_ARGUMENT",
                     "TANDEM_E_NUMERICAL", "TANDEM_E_IO", "TANDEM_E_INTERNAL", "TANDEM_TARGET_DELTA",
                     "TANDEM_TARGET_ABSOLUTE", "TANDEM_TARGET_ADVANCE", "TANDEM_PREVIEW_MAX",
                     "TANDEM_ABI_VERSION"):
            self.assertIn(name, consts)
        for name, value in consts.items():
            self.assertEqual(getattr(capi, name, None), value, name)
        self.assertEqual(capi.ABI_VERSION, consts["TANDEM_ABI_VERSION"])


class LoadedLibrary(unittest.TestCase):
    def test_loaded_functions_carry_the_declared_types(self):
        try:
            lib = capi.load_library()
        except capi.CApiError as e:
            self.skipTest("libtandem not built here: %s" % e)
        for name, (restype, argtypes) in capi._SIGNATURES.items():
            fn = getattr(lib, name)
            self.assertIs(fn.restype, restype, name)
            self.assertEqual(list(fn.argtypes), list(argtypes), name)
        self.assertEqual(capi.abi_version(lib), capi.ABI_VERSION)
        self.assertRegex(capi.version(lib), r"^\d+\.\d+\.\d+$")
        self.assertIs(capi.load_library(), lib)              # loaded and declared once

    def test_another_abi_is_refused_with_a_clear_error(self):
        class Fn:
            def __init__(self, v):
                self.v = v

            def __call__(self):
                return self.v

        class Old:                                          # a library from before tandem_abi_version
            pass

        class Newer:
            tandem_abi_version = Fn(capi.ABI_VERSION + 1)

        self.assertIn("no tandem_abi_version", capi._abi_problem(Old(), "old.so"))
        self.assertIn("implements C API ABI %d" % (capi.ABI_VERSION + 1), capi._abi_problem(Newer(), "new.so"))
        with tempfile.TemporaryDirectory() as d:
            fake = pathlib.Path(d) / "libtandem_fake.so"
            fake.write_bytes(b"")
            with mock.patch.object(capi.ctypes, "CDLL", lambda p: Newer()):
                with self.assertRaisesRegex(capi.CApiError, r"ABI %d.*written for ABI %d"
                                            % (capi.ABI_VERSION + 1, capi.ABI_VERSION)):
                    capi.load_library(str(fake))


if __name__ == "__main__":
    unittest.main()

"""Every entry point starts: ``--help`` of ``python3 -m tandem_client``, of the console script
of setup.cfg and of each of their subcommands, and of the C++ ``tandem`` (and each of its
subcommands) and ``tandemd``, exits 0 with usage text on stdout and no traceback on stderr.

The subcommands are not listed here: the Python ones are read from the argparse parser, the C++
ones from the "Subcommands:" section that CLI11 prints in ``tandem --help``, so a new
subcommand is covered without touching this file. The C++ checks skip with a message when the
binaries are not built ($TANDEM_BIN, the colcon build/install, or PATH; see test_daemon_interop)."""

import argparse
import configparser
import os
import pathlib
import re
import subprocess
import sys
import unittest

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))
from test_daemon_interop import find_binary  # noqa: E402
from tandem_client import cli  # noqa: E402

PKG_DIR = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
# What a crash looks like on stderr: a Python traceback, an uncaught C++ exception, a sanitizer.
CRASH = re.compile(r"Traceback \(most recent call last\)|terminate called|what\(\):|Sanitizer|Segmentation fault")


def argparse_commands(parser, prefix=()):
    """(argv prefix, parser) of ``parser`` and of every subcommand under it, depth first."""
    yield prefix, parser
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for name, sub in action.choices.items():
                yield from argparse_commands(sub, prefix + (name,))


def cli11_subcommands(help_text):
    """The names listed under CLI11's "Subcommands:" heading of a --help text: each entry starts
    two spaces in (a long description continues further in); a blank line ends the section."""
    lines = help_text.splitlines()
    starts = [i for i, line in enumerate(lines) if line.strip() == "Subcommands:"]
    names = []
    for line in lines[starts[0] + 1:] if starts else []:
        if not line.strip():
            break
        m = re.match(r"  (?! )(\S+)", line)
        if m:
            names.append(m.group(1))
    return names


def console_scripts():
    """{name: "module:function"} of setup.cfg's console_scripts."""
    cfg = configparser.ConfigParser()
    cfg.read(os.path.join(PKG_DIR, "setup.cfg"))
    text = cfg.get("options.entry_points", "console_scripts", fallback="")
    pairs = (line.split("=", 1) for line in text.splitlines() if "=" in line)
    return {k.strip(): v.strip() for k, v in pairs}


class HelpTestCase(unittest.TestCase):
    def help_problem(self, argv):
        """None when ``argv`` (ending in --help) exits 0 with usage text and no crash on stderr,
        else what is wrong with it."""
        try:
            r = subprocess.run(argv, cwd=PKG_DIR, capture_output=True, text=True, timeout=60,
                               stdin=subprocess.DEVNULL)
        except subprocess.TimeoutExpired:
            return "%s: no answer in 60 s" % " ".join(argv)
        what = []
        if r.returncode != 0:
            what.append("exit %d" % r.returncode)
        if "usage:" not in r.stdout.lower() or not r.stdout.strip():
            what.append("no usage text on stdout (%r)" % r.stdout[:200])
        if CRASH.search(r.stderr):
            what.append("crash on stderr")
        if what:
            return "%s: %s\n%s" % (" ".join(argv), ", ".join(what), r.stderr[-2000:])
        return None

    def check_all(self, commands):
        problems = [p for p in (self.help_problem(argv) for argv in commands) if p]
        self.assertEqual(problems, [], "\n\n".join(problems))


class PythonClientHelp(HelpTestCase):
    def test_every_subcommand_formats_its_help_in_process(self):
        # argparse %-formats help strings: a bare '%' fails here with the name of the command.
        for path, parser in argparse_commands(cli._parser()):
            with self.subTest(command=" ".join(path)):
                self.assertIn("usage:", parser.format_help())

    def test_module_and_every_subcommand_answer_help(self):
        paths = [path for path, _ in argparse_commands(cli._parser())]
        self.assertGreater(len(paths), 1, "no subcommands found in the parser")
        self.check_all([[sys.executable, "-m", "tandem_client"] + list(path) + ["--help"] for path in paths])
        print("python3 -m tandem_client --help: %d commands" % len(paths))

    def test_console_scripts_answer_help(self):
        scripts = console_scripts()
        self.assertTrue(scripts, "setup.cfg declares no console_scripts")
        commands = []
        for name, target in scripts.items():
            module, func = target.split(":")
            code = "import sys; from %s import %s as f; sys.argv[0] = %r; sys.exit(f())" % (module, func, name)
            commands.append([sys.executable, "-c", code, "--help"])
        self.check_all(commands)


class CppHelp(HelpTestCase):
    def binary(self, name):
        path = find_binary(name)
        if not path:
            self.skipTest("%s not built (build with colcon or set TANDEM_BIN)" % name)
        return path

    def commands_of(self, argv, depth=0):
        """argv + [--help] and the same for every subcommand (and theirs) found in that help."""
        r = subprocess.run(argv + ["--help"], capture_output=True, text=True, timeout=60, stdin=subprocess.DEVNULL)
        out = [argv + ["--help"]]
        if depth < 3:
            for name in cli11_subcommands(r.stdout):
                out += self.commands_of(argv + [name], depth + 1)
        return out

    def test_tandem_and_every_subcommand_answer_help(self):
        tandem = self.binary("tandem")
        commands = self.commands_of([tandem])
        self.assertGreater(len(commands), 1, "no subcommands found in 'tandem --help'")
        self.check_all(commands)
        for argv in commands[1:]:             # the parse found real subcommands: each names itself
            r = subprocess.run(argv, capture_output=True, text=True, timeout=60, stdin=subprocess.DEVNULL)
            self.assertRegex(r.stdout, r"Usage: .*\b%s\b" % re.escape(argv[-2]), argv)
        print("tandem --help: %d commands" % len(commands))

    def test_tandemd_answers_help(self):
        self.check_all(self.commands_of([self.binary("tandemd")]))


class Cli11Parsing(unittest.TestCase):
    def test_subcommand_section(self):
        text = ("tool\nUsage: tool [OPTIONS] SUBCOMMAND\n\nOptions:\n  -h,--help    Print this help\n\n"
                "Subcommands:\n  gpmp         Fit, with a 95 % band\n  a-very-long-subcommand-name\n"
                "                 its description on the next line\n  train        Train\n\nFooter text\n")
        self.assertEqual(cli11_subcommands(text), ["gpmp", "a-very-long-subcommand-name", "train"])
        self.assertEqual(cli11_subcommands("Usage: tandemd [OPTIONS]\n\nOptions:\n  -h,--help  Help\n"), [])


if __name__ == "__main__":
    unittest.main()

"""The integrator's structs and constants, described once (mmgen.integrator_interface), agree everywhere.

The header renders its structs and #defines from the description and the binding builds its ctypes
structures from it; these tests ask the compiler itself where it put every member (a small C program
printing offsetof and sizeof of each, built against the generated header), and show that a library
whose header puts two members of the same type in each other's place, which sizeof alone cannot see,
is refused on load.
"""
from __future__ import annotations

import ctypes
import re
import subprocess
from types import SimpleNamespace

import pytest

import mmgen
from mmgen import integrator_interface as interface
from mmgen.build import find_compiler
from mmgen.runtime.run.c_stretch import CIntegrator, _c_types

SHAPE = (2, 1, 1, 0)        # two robots: the per-robot members are arrays
STRICT = ["-std=c99", "-Wall", "-Wextra", "-Wpedantic", "-Werror"]


def compile_library(directory, prefix, output):
    subprocess.run([*find_compiler().split(), *STRICT, "-O1", "-fPIC", "-shared", "-o", str(output),
                    str(directory / f"{prefix}.c"), str(directory / f"{prefix}_integrator.c"), "-lm"],
                   check=True, capture_output=True, text=True)


def test_every_member_lies_where_the_compiler_puts_it(tmp_path):
    report = mmgen.generate(*SHAPE, output=tmp_path, compile=False)
    prefix, directory = report.config.prefix, report.directory
    lines = []
    for which, struct in enumerate(interface.STRUCTS):
        c = struct.typedef(prefix)
        lines.append(f'    printf("{which} * %ld\\n", (long)sizeof({c}));')
        for f in struct.fields():
            lines.append(f'    printf("{which} {f.name} %ld %ld\\n", (long)offsetof({c}, {f.name}), '
                         f'(long)sizeof((({c} *)0)->{f.name}));')
    program = tmp_path / "offsets.c"
    program.write_text(f'#include <stddef.h>\n#include <stdio.h>\n#include "{prefix}_integrator.h"\n'
                       "int main(void)\n{\n" + "\n".join(lines) + "\n    return 0;\n}\n")
    binary = tmp_path / "offsets"
    subprocess.run([*find_compiler().split(), *STRICT, f"-I{directory}", "-o", str(binary), str(program)],
                   check=True)
    printed = subprocess.run([str(binary)], capture_output=True, text=True, check=True).stdout.split("\n")
    compiler = [tuple(line.split()) for line in printed if line]
    binding = []
    for which, struct in enumerate(_c_types(SHAPE[0])):
        binding.append((str(which), "*", str(ctypes.sizeof(struct))))
        binding.extend((str(which), name, str(getattr(struct, name).offset), str(getattr(struct, name).size))
                       for name, _ in struct._fields_)
    assert compiler == binding


def test_a_library_with_two_members_swapped_is_refused(tmp_path):
    report = mmgen.generate(*SHAPE, output=tmp_path, compile=False)
    prefix, directory = report.config.prefix, report.directory
    header = directory / f"{prefix}_integrator.h"
    text = header.read_text()
    good = tmp_path / "libgood.so"
    compile_library(directory, prefix, good)
    CIntegrator(SimpleNamespace(name=prefix, library_path=str(good)), mmgen.Shape(*SHAPE))
    # t0 and t: two doubles, side by side in the status struct; same size, same alignment
    first, second = re.search(r"\n    double t0;.*", text).group(), re.search(r"\n    double t;.*", text).group()
    header.write_text(text.replace(first, "\0").replace(second, first).replace("\0", second))
    swapped = tmp_path / "libswapped.so"
    compile_library(directory, prefix, swapped)
    with pytest.raises(RuntimeError, match=r"Status struct differs .*\('t0', 8, 8\).*\('t0', 0, 8\)"):
        CIntegrator(SimpleNamespace(name=prefix, library_path=str(swapped)), mmgen.Shape(*SHAPE))


def test_the_header_defines_every_constant_as_described(tmp_path):
    report = mmgen.generate(*SHAPE, output=tmp_path, compile=False)
    header = (report.directory / f"{report.config.prefix}_integrator.h").read_text()
    P = report.config.prefix.upper()
    for constant in interface.CONSTANTS:
        assert re.findall(rf"#define {P}_{constant.name} (\S+)\n", header) == [constant.c_text], constant.name

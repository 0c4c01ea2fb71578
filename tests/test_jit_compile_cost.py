"""What the compiled code may not do because of what it costs to compile.

An array assigned to a slice inside numba-compiled code (``a[0:2] = b``, ``a[i, :12] = y[:12]``)
makes numba compile its shape-mismatch error, whose message formatting (string joins and
conversions) took about 2.5 s of CPU for every compiled entry point that had one: of the order of
a fifth of the whole precompile step (70 against 87 s of CPU on the 2-core machine once the last
ones were written as loops). This test reads the compiled modules' sources and fails on such an
assignment in a function compiled by ``njit``; a scalar assigned to a slice (``a[:] = 0.0``) is
fine. (A whole row assigned by an integer index, ``K[0] = k0``, does the same but cannot be told
from an element's assignment without the types; those are loops as well.)
"""

import ast
from pathlib import Path

import pytest

import mjgait

PKG = Path(mjgait.__file__).resolve().parent
COMPILED = sorted([*PKG.glob("engines/analytic/*.py"), PKG / "engines" / "mujoco" / "kernel.py",
                   PKG / "engines" / "mujoco" / "push_kernel.py", PKG / "walker" / "geometry.py"])


def _is_njit(dec: ast.expr) -> bool:
    f = dec.func if isinstance(dec, ast.Call) else dec
    return (isinstance(f, ast.Name) and f.id == "njit") or (isinstance(f, ast.Attribute) and f.attr == "njit")


def _has_slice(node: ast.expr) -> bool:
    if not isinstance(node, ast.Subscript):
        return False
    s = node.slice
    parts = s.elts if isinstance(s, ast.Tuple) else [s]
    return any(isinstance(p, ast.Slice) for p in parts)


def _array_to_slice(fn: ast.FunctionDef) -> list[int]:
    lines = []
    for node in ast.walk(fn):
        if isinstance(node, ast.Assign):
            targets, value = node.targets, node.value
        elif isinstance(node, (ast.AugAssign, ast.AnnAssign)) and node.value is not None:
            targets, value = [node.target], node.value
        else:
            continue
        scalar = isinstance(value, ast.Constant) or (isinstance(value, ast.UnaryOp)
                                                     and isinstance(value.operand, ast.Constant))
        if not scalar and any(_has_slice(t) for t in targets):
            lines.append(node.lineno)
    return lines


def _njit_functions(path: Path):
    tree = ast.parse(path.read_text(), filename=str(path))
    for node in ast.walk(tree):
        if isinstance(node, ast.FunctionDef) and any(_is_njit(d) for d in node.decorator_list):
            yield node


def test_the_check_sees_an_array_assigned_to_a_slice():
    src = "@njit(cache=True)\ndef f(a, b):\n    a[:] = 0.0\n    a[0:2] = b\n    a[1, :3] += b[:3]\n    a[0] = b[0]\n"
    (fn,) = [n for n in ast.walk(ast.parse(src)) if isinstance(n, ast.FunctionDef)]
    assert _array_to_slice(fn) == [4, 5]


@pytest.mark.parametrize("path", COMPILED, ids=lambda p: p.name)
def test_no_array_is_assigned_to_a_slice_in_compiled_code(path: Path):
    found = [f"{path.name}:{line} in {fn.name}" for fn in _njit_functions(path) for line in _array_to_slice(fn)]
    assert not found, f"write these copies as loops (see the module docstring): {found}"

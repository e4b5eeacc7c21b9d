"""The type stub's `Columns` against the native module: the columns of a pose's result are
declared once in the library (crates/uru3/src/eval/schema.rs); the stub is written by hand, so
this test keeps it from drifting (names, order, dtypes, each number's unit and meaning)."""

import ast
import os

import numpy as np

import uru3
from uru3 import _uru3
from conftest import EXAMPLES

STUB = os.path.join(os.path.dirname(__file__), "..", "python", "uru3", "_uru3.pyi")


def stub_columns():
    """`(name, dtype, comment)` of each field of the stub's `Columns`, in order."""
    text = open(STUB, encoding="utf-8").read()
    lines = text.splitlines()
    cls = next(
        n for n in ast.parse(text).body if isinstance(n, ast.ClassDef) and n.name == "Columns"
    )
    out = []
    for node in cls.body:
        if isinstance(node, ast.AnnAssign):
            dtype = node.annotation.slice.attr  # npt.NDArray[np.<dtype>]
            line = lines[node.lineno - 1]
            comment = line.split("#", 1)[1].strip() if "#" in line else ""
            out.append((node.target.id, dtype, comment))
    return out


def test_the_stub_declares_the_schemas_columns():
    stub = stub_columns()
    assert [name for name, _, _ in stub] == list(_uru3.COLUMNS)
    assert stub[0][:2] == ("status", "uint8")
    docs = dict(_uru3.COLUMN_DOCS)
    assert list(docs) == list(_uru3.COLUMNS[1:])
    for name, dtype, comment in stub[1:]:
        assert dtype == "float64", name
        assert comment == docs[name], name
    assert uru3.COLUMN_DOCS == docs


def test_evaluate_returns_the_stubs_columns():
    m = uru3.Design.from_file(os.path.join(EXAMPLES, "optimum.toml"))
    r = uru3.evaluate(m, np.array([[0.3, 0.5, 0.9], [0.0, 0.0, 0.0]]))
    assert list(r) == [name for name, _, _ in stub_columns()]
    for name, dtype, _ in stub_columns():
        assert r[name].dtype == np.dtype(dtype), name

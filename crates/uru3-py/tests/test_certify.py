"""`uru3.certify`: the certificate of `uru3 certify --json` (all but its time), its bounds on the
safe side of a dense grid evaluated through `uru3.evaluate`, and its refusals."""

import json
import os
import warnings

import numpy as np
import pytest

import uru3
from conftest import EXAMPLES, cli

OPTIMUM = os.path.join(EXAMPLES, "optimum.toml")
REFERENCE = os.path.join(EXAMPLES, "reference.toml")


def without_time(d: dict) -> dict:
    return {k: v for k, v in d.items() if k != "seconds"}


def test_certify_is_the_clis_json_and_bounds_a_dense_grid():
    design = uru3.Design.from_file(OPTIMUM)
    got = uru3.certify(design)
    want = json.loads(cli("certify", "--design", OPTIMUM, "--json"))
    assert without_time(got.to_dict()) == without_time(want)
    assert got.certified and got.boxes.undecided == 0 and got.counter_examples == []
    # A 120 x 480 grid of the field, independently through the kernel.
    xi_x_max = 1.23
    x, z = np.meshgrid(np.linspace(0.0, xi_x_max, 120), np.linspace(0.0, 2 * np.pi, 480, endpoint=False))
    phi = [design.phi(a, b) for a, b in zip(x.ravel(), z.ravel())]
    poses = np.column_stack([z.ravel(), x.ravel(), phi])
    cols = uru3.evaluate(design, poses)
    ok = cols["status"] == uru3.OK
    assert ok.all()
    assert got.least.det_m.certified <= np.abs(cols["det_m"]).min()
    assert got.least.det_q.certified <= np.abs(cols["det_q"]).min()
    assert got.max_error_index.certified >= cols["error_index"].max()


def test_certify_refuses_a_design_without_field():
    with pytest.raises(ValueError, match=r"\[workspace\] and \[field\]"):
        uru3.certify(uru3.Design.from_file(REFERENCE))


def test_fk_is_proved_on_the_reference_design():
    design = uru3.Design.from_file(REFERENCE)
    theta = uru3.ik(design, (0.3, 0.5, 0.9)).actuated
    with warnings.catch_warnings():
        warnings.simplefilter("error", uru3.UncertifiedWarning)
        uru3.fk(design, theta)

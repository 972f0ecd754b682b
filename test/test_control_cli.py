"""crane-dynamics linearize: the model written as .npz and .mat is the Python API's."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.io
from conftest import REPO

import crane_dynamics as cd
from crane_dynamics.cli import main

pytestmark = pytest.mark.slow

CRANE = str(REPO / "config" / "polar_crane.yaml")


def test_npz_and_mat_hold_the_api_model(tmp_path, capsys):
    npz, mat = tmp_path / "model.npz", tmp_path / "out" / "model.mat"
    assert main(["linearize", CRANE, "--height", "-15", "--dt", "0.02", "--out", str(npz)]) == 0
    assert main(["linearize", CRANE, "--height", "-15", "--dt", "0.02", "--out", str(mat)]) == 0
    printed = capsys.readouterr().out
    assert "periods (s):" in printed and "discrete at dt 0.02 s: 18 states" in printed
    lin = cd.linearize(cd.load_crane(CRANE), -15.0, 0.02)
    stored = np.load(npz)
    np.testing.assert_array_equal(stored["discrete_A"], lin.discrete.A)
    np.testing.assert_array_equal(stored["continuous_C"], lin.continuous.C)
    assert list(stored["discrete_states"]) == list(lin.discrete.states)
    assert list(stored["continuous_output_units"]) == list(lin.continuous.output_units)
    matlab = scipy.io.loadmat(mat)
    np.testing.assert_array_equal(matlab["continuous_B"], lin.continuous.B)
    assert matlab["discrete_dt"].item() == 0.02
    assert [str(v[0]) for v in matlab["continuous_inputs"].ravel()] == list(lin.continuous.inputs)


def test_bad_input_is_one_line(tmp_path, capsys):
    assert main(["linearize", CRANE, "--height", "-15", "--out", str(tmp_path / "m.txt")]) == 2
    assert main(["linearize", CRANE, "--height", "-15", "--out", CRANE]) == 2
    assert main(["linearize", CRANE, "--height", "80"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 3 and all(line.startswith("crane-dynamics: error:") for line in err)
    assert "--out" in err[0] and "--out" in err[1]
    with pytest.raises(SystemExit):
        main(["linearize", CRANE, "--height", "nan"])

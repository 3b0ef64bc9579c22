"""The compiled core's Python interface: statuses and options come from C++, test hooks stay apart."""

from pathlib import Path

import numpy as np
import pytest

import cdprkit
from cdprkit import _core
from cdprkit.fk import results
from cdprkit.fk.interval import solver_params


def test_status_names_come_from_the_enum():
    assert _core.STATUS_NAMES == tuple(s.name for s in _core.Status)
    assert [s.value for s in _core.Status] == list(range(len(_core.STATUS_NAMES)))
    assert set(_core.CERTIFYING_STATUSES) <= set(_core.STATUS_NAMES)
    assert {"unique", "multiple", "none"} <= set(_core.CERTIFYING_STATUSES)
    assert not {"undecided", "invalid_input"} & set(_core.CERTIFYING_STATUSES)
    assert set(_core.STATUS_MEANINGS) == set(_core.STATUS_NAMES)
    assert all(_core.STATUS_MEANINGS[s.name] == s.__doc__ for s in _core.Status)
    assert results.STATUSES == _core.STATUS_NAMES
    assert results.CERTIFYING_STATUSES == _core.CERTIFYING_STATUSES


def test_solver_params_round_trip_every_field():
    defaults = _core.SolverParams()
    for name in _core.SolverParams.FIELDS:
        value = getattr(defaults, name)
        new = {bool: (not value) if isinstance(value, bool) else None}.get(type(value))
        if isinstance(value, str):
            new = {"smear": "widest", "widest": "smear", "lifo": "fifo", "fifo": "lifo"}[value]
        elif isinstance(value, (int, float)) and not isinstance(value, bool):
            new = type(value)(value * 2 + 1)
        params = solver_params({name: new})
        assert getattr(params, name) == new != value
        assert all(getattr(params, other) == getattr(defaults, other)
                   for other in _core.SolverParams.FIELDS if other != name)


def test_unknown_or_badly_typed_options_name_themselves():
    with pytest.raises(ValueError, match="unknown solver option 'region_split'") as info:
        solver_params({"region_split": 4})  # read by nothing, so no longer an option
    assert all(name in str(info.value) for name in _core.SolverParams.FIELDS)
    with pytest.raises(ValueError, match="'max_boxes' must be a int"):
        solver_params({"max_boxes": "many"})
    with pytest.raises(ValueError, match="bisector must be 'smear' or 'widest'"):
        solver_params({"bisector": "random"})
    with pytest.raises(ValueError, match="buffer must be 'lifo' or 'fifo'"):
        solver_params({"buffer": "heap"})
    geometry = cdprkit.Geometry.from_yaml(Path(__file__).parent.parent / "geometries" / "ipanema3.yaml")
    with pytest.raises(ValueError, match="unknown solver option 'max_box'"):
        cdprkit.solve(geometry, np.ones(geometry.num_cables), max_box=3)


def test_network_takes_named_arrays_only():
    arrays = {"layers.0.weight": np.zeros((1, 2, 3)), "layers.0.bias": np.zeros((1, 1, 3)),
              "input.low": np.zeros(2), "input.high": np.ones(2), "output.mean": np.zeros(3), "output.std": np.ones(3)}
    shape = dict(inputs=2, outputs=3, groups=1, squared=False, activation="tanh", widths=[2, 3])
    net = _core.Network(**shape, arrays=arrays)
    np.testing.assert_array_equal(net.predict(np.ones((4, 2))), np.zeros((4, 3)))
    with pytest.raises(ValueError, match="'output.std' is missing"):
        _core.Network(**shape, arrays={k: v for k, v in arrays.items() if k != "output.std"})
    with pytest.raises(TypeError):
        _core.Network(*shape.values(), arrays)  # no positional arguments


def test_production_code_does_not_use_the_testing_module():
    package = Path(cdprkit.__file__).parent
    users = [str(p.relative_to(package)) for p in package.rglob("*.py") if "_testing" in p.read_text()]
    assert not users
    assert hasattr(_core._testing, "interval_op") and not hasattr(_core, "interval_op")
    assert not hasattr(_core.IntervalModel, "contract")


def test_the_typing_stub_lists_every_solver_option():
    """_core.pyi declares each bound SolverParams field (a new option is added in both places)."""
    import re

    stub = (Path(cdprkit.__file__).parent / "_core.pyi").read_text()
    block = stub[stub.index("class SolverParams:"):stub.index("def __init__", stub.index("class SolverParams:"))]
    declared = re.findall(r"^    ([a-z_0-9]+): ", block, flags=re.M)
    assert sorted(declared) == sorted(_core.SolverParams.FIELDS)

"""BufferedFunction: the zero-copy CasADi call the lane-change NMPC uses every tick."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from maneuvers.fastcall import BufferedFunction


def _qp_solver() -> ca.Function:
    x = ca.SX.sym("x", 3)
    p = ca.SX.sym("p", 3)
    nlp = {"x": x, "p": p, "f": ca.sumsqr(x - p), "g": ca.vertcat(x[0] + x[1], x[2] * x[2])}
    return ca.nlpsol("s", "ipopt", nlp, {"print_time": False, "calc_lam_p": False,
                                         "ipopt": {"print_level": 0, "sb": "yes"}})


def test_same_result_as_the_dict_call() -> None:
    f = _qp_solver()
    fast = BufferedFunction(f)
    args = {"x0": np.zeros(3), "p": np.array([1.0, 2.0, 3.0]), "lbx": -np.ones(3) * 5,
            "ubx": np.ones(3) * 5, "lbg": np.array([-np.inf, 0.0]), "ubg": np.array([2.0, 4.0])}
    ref = f(**args)
    out = fast(args)
    for name in ("x", "f", "g", "lam_x", "lam_g"):
        np.testing.assert_allclose(out[name], np.asarray(ref[name]).ravel(), atol=1e-9)
    # the constraint x0 + x1 <= 2 and x2^2 <= 4 are active: a known answer
    np.testing.assert_allclose(out["x"], [0.5, 1.5, 2.0], atol=1e-6)
    assert fast.stats()["success"]


def test_missing_inputs_take_the_function_defaults() -> None:
    """lbx/ubx left out mean unbounded (CasADi's -inf/+inf), not zero."""
    fast = BufferedFunction(_qp_solver())
    out = fast({"p": np.array([1.0, 0.5, 1.0]), "lbg": np.array([-np.inf, 0.0]),
                "ubg": np.array([10.0, 10.0])})
    np.testing.assert_allclose(out["x"], [1.0, 0.5, 1.0], atol=1e-6)
    # a bounded call, then an unbounded one: the earlier bounds must not linger
    fast({"p": np.ones(3), "lbx": np.zeros(3), "ubx": np.zeros(3),
          "lbg": np.array([-np.inf, 0.0]), "ubg": np.array([10.0, 10.0])})
    out = fast({"p": np.array([1.0, 0.5, 1.0]), "lbg": np.array([-np.inf, 0.0]),
                "ubg": np.array([10.0, 10.0])})
    np.testing.assert_allclose(out["x"], [1.0, 0.5, 1.0], atol=1e-6)


def test_outputs_are_views_overwritten_by_the_next_call() -> None:
    x = ca.SX.sym("x", 2)
    fast = BufferedFunction(ca.Function("twice", [x], [2 * x], ["x"], ["y"]))
    first = fast({"x": np.array([1.0, 2.0])})["y"]
    kept = first.copy()
    fast({"x": np.array([5.0, 6.0])})
    np.testing.assert_array_equal(kept, [2.0, 4.0])
    np.testing.assert_array_equal(first, [10.0, 12.0])


def test_unknown_input_and_wrong_size_are_errors() -> None:
    x = ca.SX.sym("x", 2)
    fast = BufferedFunction(ca.Function("twice", [x], [2 * x], ["x"], ["y"]))
    with pytest.raises(KeyError):
        fast({"z": np.zeros(2)})
    with pytest.raises(ValueError):
        fast({"x": np.zeros(3)})


def test_sparse_input_is_refused() -> None:
    x = ca.SX.sym("x", ca.Sparsity.diag(2))
    with pytest.raises(ValueError, match="not dense"):
        BufferedFunction(ca.Function("f", [x], [ca.sum1(ca.sum2(x))], ["x"], ["y"]))


def test_matrix_inputs_are_passed_column_major() -> None:
    """CasADi stores matrices column by column; a numpy matrix goes in as that matrix."""
    X = ca.SX.sym("X", 2, 2)
    f = ca.Function("pick", [X], [ca.vertcat(X[0, 1], X[1, 0])], ["X"], ["y"])
    A = np.array([[1.0, 2.0], [3.0, 4.0]])
    np.testing.assert_array_equal(BufferedFunction(f)({"X": A})["y"],
                                  np.asarray(f(A)).ravel())
    np.testing.assert_array_equal(BufferedFunction(f)({"X": A})["y"], [2.0, 3.0])

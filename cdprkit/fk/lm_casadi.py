"""Levenberg-Marquardt forward kinematics as casadi functions (paper, equation 2).

The unknowns are x = (r, angles) with XYZ angles (R = Rx(a) Ry(b) Rz(c)); the residuals are

    Psi_i(x) = ||a_i - r - R b_i||^2 - l_i^2,    i = 1..m.

`build_lm_functions(geometry)` returns casadi functions with the geometry's numbers baked in:

* ``residual(x, l) -> psi`` (m,), and ``jacobian(x, l) -> J`` (m, 6);
* ``lm_step(x, l, mu) -> (x', mu', accepted)``: one damped Gauss-Newton step
  (J^T J + mu diag(J^T J) + mu I) dx = -J^T psi, accepted when it lowers ||psi||, mu divided by
  3 on acceptance and multiplied by 4 on rejection;
* ``lm_solve(l, x0) -> (x, residual_norm, mu)``: `iterations` unrolled steps from x0 (no branches,
  fixed cost, suitable for a real-time controller).

They are saved with casadi's own serialisation (`save_lm_functions`, loaded back without running
Python code) and, optionally, as generated C source (`generate_c`).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

FUNCTION_NAMES = ("residual", "jacobian", "lm_step", "lm_solve")


def _rotation(ca, angles):
    a, b, c = angles[0], angles[1], angles[2]
    rx = ca.vertcat(ca.horzcat(1, 0, 0), ca.horzcat(0, ca.cos(a), -ca.sin(a)), ca.horzcat(0, ca.sin(a), ca.cos(a)))
    ry = ca.vertcat(ca.horzcat(ca.cos(b), 0, ca.sin(b)), ca.horzcat(0, 1, 0), ca.horzcat(-ca.sin(b), 0, ca.cos(b)))
    rz = ca.vertcat(ca.horzcat(ca.cos(c), -ca.sin(c), 0), ca.horzcat(ca.sin(c), ca.cos(c), 0), ca.horzcat(0, 0, 1))
    return rx @ ry @ rz


def build_lm_functions(geometry, iterations: int = 20, damping: float = 1e-3) -> dict:
    """casadi Functions residual, jacobian, lm_step and lm_solve for this geometry (see module doc)."""
    import casadi as ca

    m = geometry.num_cables
    anchors, platform = np.asarray(geometry.anchors), np.asarray(geometry.platform_points)
    x = ca.SX.sym("x", 6)
    lengths = ca.SX.sym("l", m)
    mu = ca.SX.sym("mu")
    rotation = _rotation(ca, x[3:6])
    psi = []
    for i in range(m):
        d = ca.DM(anchors[i]) - x[0:3] - rotation @ ca.DM(platform[i])
        psi.append(ca.dot(d, d) - lengths[i] ** 2)
    psi = ca.vertcat(*psi)
    jac = ca.jacobian(psi, x)
    residual = ca.Function("residual", [x, lengths], [psi], ["x", "l"], ["psi"])
    jacobian = ca.Function("jacobian", [x, lengths], [jac], ["x", "l"], ["J"])

    hessian = jac.T @ jac
    gradient = jac.T @ psi
    system = hessian + mu * ca.diag(ca.diag(hessian)) + mu * ca.SX.eye(6)
    dx = -ca.solve(system, gradient)
    x_try = x + dx
    cost = ca.dot(psi, psi)
    psi_try = residual(x_try, lengths)
    accepted = ca.dot(psi_try, psi_try) < cost
    step = ca.Function(
        "lm_step",
        [x, lengths, mu],
        [ca.if_else(accepted, x_try, x), ca.if_else(accepted, mu / 3, mu * 4), accepted],
        ["x", "l", "mu"],
        ["x_next", "mu_next", "accepted"],
    )

    l_mx, x0 = ca.MX.sym("l", m), ca.MX.sym("x0", 6)
    x_k, mu_k = x0, ca.MX(damping)
    for _ in range(iterations):
        x_k, mu_k, _accepted = step(x_k, l_mx, mu_k)
    norm = ca.norm_2(residual(x_k, l_mx))
    solve = ca.Function("lm_solve", [l_mx, x0], [x_k, norm, mu_k], ["l", "x0"], ["x", "residual_norm", "mu"])
    return {"residual": residual, "jacobian": jacobian, "lm_step": step, "lm_solve": solve}


def build_lm_function(geometry, iterations: int = 20, damping: float = 1e-3):
    """Only the solver: ``lm_solve(l, x0) -> (x, residual_norm, mu)`` (see `build_lm_functions`)."""
    return build_lm_functions(geometry, iterations, damping)["lm_solve"]


def save_lm_functions(functions: dict, folder) -> list[Path]:
    """Write each function as `<name>.casadi` (casadi serialisation) into folder."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    written = []
    for name in FUNCTION_NAMES:
        path = folder / f"{name}.casadi"
        functions[name].save(str(path))
        written.append(path)
    return written


def load_lm_functions(folder) -> dict:
    import casadi as ca

    folder = Path(folder)
    return {name: ca.Function.load(str(folder / f"{name}.casadi")) for name in FUNCTION_NAMES}


def load_lm_function(folder, name: str = "lm_solve"):
    """One saved function (`residual`, `jacobian`, `lm_step` or `lm_solve`) from a folder."""
    import casadi as ca

    if name not in FUNCTION_NAMES:
        raise ValueError(f"unknown LM function {name!r}; one of {', '.join(FUNCTION_NAMES)}")
    return ca.Function.load(str(Path(folder) / f"{name}.casadi"))


def generate_c(functions: dict, folder, basename: str = "cdprkit_lm") -> list[Path]:
    """Generate `<basename>.c` and `<basename>.h` with all functions (casadi's C code generator)."""
    import casadi as ca

    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    generator = ca.CodeGenerator(f"{basename}.c", {"with_header": True})
    for name in FUNCTION_NAMES:
        generator.add(functions[name])
    generator.generate(str(folder) + "/")
    return [folder / f"{basename}.c", folder / f"{basename}.h"]

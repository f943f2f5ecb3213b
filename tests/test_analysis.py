"""propfail.analysis: periodic solutions, linearisation, controllability, Riccati/LQR.

Printed values are asserted to the paper's printed digits where the stated parameters reproduce
them (two and three lost); the one-lost values (50)-(53) are asserted within documented
tolerances (see docs/errata.md, "What the stated parameters reproduce, and what they do not").
"""

from __future__ import annotations

import numpy as np
import pytest

import propfail
from propfail import analysis as an

scipy_linalg = pytest.importorskip("scipy.linalg")

ONE, TWO, THREE = (4,), (2, 4), (2, 3, 4)


@pytest.fixture(scope="module")
def v():
    return propfail.Vehicle.paper() if hasattr(propfail.Vehicle, "paper") else propfail.Vehicle()


def _omega_dot(v, sol, rigid_body="paper"):
    """omega_dot of the simulator's full nonlinear dynamics at the periodic solution."""
    x = np.zeros(17)
    x[6] = 1.0
    x[10:13] = sol.omega_body
    x[13:17] = sol.propeller_speeds
    d = propfail._core.derivative(v, list(x), list(sol.propeller_speeds), rigid_body=rigid_body)
    return np.asarray(d)[10:13]


# ------------------------------------------------------------------------ periodic solutions


def test_two_lost_printed_digits(v):
    s = an.periodic_solution(v, TWO)
    assert s.forces.shape == (4,) and s.propeller_speeds.shape == (4,)
    assert s.omega_body.shape == (3,) and s.primary_axis.shape == (3,)
    assert round(s.forces[0], 2) == 2.45 and round(s.forces[2], 2) == 2.45  # (57)
    assert s.forces[1] == 0 and s.forces[3] == 0
    assert round(s.propeller_speeds[0]) == -619 and round(s.propeller_speeds[2]) == -619  # (58)
    np.testing.assert_array_equal(np.round(s.omega_body, 1), [0.0, 0.0, 30.1])  # (59)
    np.testing.assert_allclose(s.primary_axis, [0, 0, 1], atol=1e-14)  # (25)
    assert s.radius < 1e-12 and s.within_limits and s.rho is None
    np.testing.assert_allclose(_omega_dot(v, s), 0, atol=1e-9)


def test_three_lost_printed_digits(v):
    s = an.periodic_solution(v, THREE)
    assert round(s.forces[0], 2) == 5.37  # (62)
    assert round(s.propeller_speeds[0]) == -915
    np.testing.assert_array_equal(np.round(s.omega_body, 1), [14.7, 0.0, 33.0])  # (63)
    np.testing.assert_array_equal(np.round(s.primary_axis, 2), [0.41, 0.0, 0.91])  # (64)
    assert not s.within_limits  # 5.37 N > f_max = 3.8 N, as V-F says
    assert an.periodic_solution(v.replace(f_max=7.6) if hasattr(v, "replace") else
                                propfail.Vehicle(f_max=7.6), THREE).within_limits
    np.testing.assert_allclose(_omega_dot(v, s), 0, atol=1e-9)
    np.testing.assert_allclose(_omega_dot(v, s, "exact"), 0, atol=1e-9)


def test_one_lost_rho_half_documented_tolerance(v):
    # Measured with the stated parameters: f1 = 2.0403 N (printed 2.05), q = 5.366 (5.69, -5.7 %),
    # r = 18.808 (18.89), n = (0, 0.2744, 0.9616) ((0, 0.289, 0.958), n_y -5.1 %), R = 7.3 mm (8).
    # The printed values satisfy (16)-(18), (21) but not (12) (docs/errata.md): tolerances are the measured
    # deviations plus a margin, 1 % on f and r, 7 % on q and n_y.
    s = an.periodic_solution(v, ONE, rho=0.5)
    assert s.rho == 0.5
    assert s.forces[0] == pytest.approx(2.05, rel=0.01)
    assert s.forces[2] == pytest.approx(s.forces[0], rel=1e-14)
    assert s.forces[1] == pytest.approx(1.02, rel=0.01)
    assert s.forces[3] == 0
    assert abs(s.omega_body[0]) < 1e-12
    assert s.omega_body[1] == pytest.approx(5.69, rel=0.07)
    assert s.omega_body[2] == pytest.approx(18.89, rel=0.01)
    assert s.primary_axis[1] == pytest.approx(0.289, rel=0.07)
    assert s.primary_axis[2] == pytest.approx(0.958, rel=0.01)
    assert s.radius == pytest.approx(0.008, abs=0.001)
    assert s.within_limits
    np.testing.assert_allclose(_omega_dot(v, s), 0, atol=1e-9)
    # (16)-(20) are consistent.
    np.testing.assert_allclose(s.primary_axis, s.epsilon * s.omega_body, atol=1e-13)
    assert s.total_thrust * s.primary_axis[2] == pytest.approx(v.mass * v.gravity, rel=1e-12)
    assert s.period == pytest.approx(2 * np.pi / np.linalg.norm(s.omega_body), rel=1e-12)
    # Default rho is the paper's 0.5.
    assert an.periodic_solution(v, ONE).forces[0] == pytest.approx(s.forces[0], rel=1e-14)


def test_signs_and_read_only(v):
    s = an.periodic_solution(v, ONE)
    assert s.propeller_speeds[0] < 0 and s.propeller_speeds[1] > 0 and s.propeller_speeds[2] < 0
    assert s.primary_axis[2] > 0
    with pytest.raises(ValueError):
        s.forces[0] = 1.0
    with pytest.raises(Exception):
        s.epsilon = 1.0  # frozen


@pytest.mark.parametrize("lost", [(1,), (2,), (3,), (4,), (1, 3), (2, 4), (1, 2, 3), (1, 2, 4), (1, 3, 4), (2, 3, 4)])
def test_every_index_is_a_periodic_solution(v, lost):
    s = an.periodic_solution(v, lost)
    np.testing.assert_allclose(_omega_dot(v, s), 0, atol=1e-9)
    for i in lost:
        assert s.forces[i - 1] == 0 and s.propeller_speeds[i - 1] == 0
    assert s.check(v) < 1e-10
    # By symmetry every index gives the same |omega| and thrust as the paper's choice.
    ref = an.periodic_solution(v, {1: ONE, 2: TWO, 3: THREE}[len(lost)])
    assert np.linalg.norm(s.omega_body) == pytest.approx(np.linalg.norm(ref.omega_body), rel=1e-10)
    assert s.total_thrust == pytest.approx(ref.total_thrust, rel=1e-10)


def test_rho_two_and_bad_inputs(v):
    with pytest.raises(ValueError, match="rho = 2"):
        an.periodic_solution(v, ONE, rho=2.0)
    with pytest.raises(ValueError, match="adjacent"):
        an.periodic_solution(v, (1, 2))
    with pytest.raises(ValueError, match="lost"):
        an.periodic_solution(v, ())
    with pytest.raises(ValueError, match="lost"):
        an.periodic_solution(v, (5,))
    with pytest.raises(ValueError, match="rho"):
        an.periodic_solution(v, TWO, rho=0.5)
    with pytest.raises(ValueError, match="rho"):
        an.periodic_solution(v, ONE, rho=float("nan"))
    with pytest.raises(ValueError, match="rho"):
        an.periodic_solution(v, ONE, rho=-0.1)
    with pytest.raises(ValueError, match="gamma"):
        an.periodic_solution(propfail.Vehicle(gamma=0.0), TWO)
    with pytest.raises(TypeError):
        an.periodic_solution("paper", TWO)


def test_rho_sweep_fig3(v):
    rhos = np.linspace(0, 4, 401)
    sw = an.rho_sweep(v, rhos)
    assert sw[200] is None  # rho = 2
    ok = [(r, s) for r, s in zip(rhos, sw) if s is not None]
    assert len(ok) == 400
    two = an.periodic_solution(v, TWO)
    assert sw[0].omega_body[2] == pytest.approx(two.omega_body[2], rel=1e-12)  # rho = 0
    for r, s in ok:
        assert s.primary_axis[2] > 0
        assert (s.yaw_rate > 0) == (r < 2)  # rotation reverses after rho = 2
    # Minima (Fig. 3 prints 19.0 at 0.655 and 2.04 N at 0.563; measured 18.62 at 0.675 and
    # 2.029 N at 0.579 with the stated parameters: within 3 % / 1 % and 0.05 in rho).
    fine = np.linspace(0.3, 1.0, 701)
    sf = an.rho_sweep(v, fine)
    w = np.array([np.linalg.norm(s.omega_body) for s in sf])
    f = np.array([s.forces[0] for s in sf])
    assert w.min() == pytest.approx(19.0, rel=0.03) and abs(fine[w.argmin()] - 0.655) < 0.05
    assert f.min() == pytest.approx(2.04, rel=0.01) and abs(fine[f.argmin()] - 0.563) < 0.05


def test_solution_from_another_vehicle_is_rejected(v):
    s = an.periodic_solution(v, ONE)
    other = propfail.Vehicle(mass=0.6)
    assert s.check(other) > 1e-4
    with pytest.raises(ValueError, match="solution"):
        an.reduced_attitude_model(other, s)


# ------------------------------------------------------------------------ linearisation


def test_reduced_model_matches_27_33_35(v):
    k = v.arm_length / v.inertia_body[0]
    for lost, b_expected in ((ONE, [[0, k], [k, 0], [0, 0], [0, 0]]), (TWO, [[0], [k], [0], [0]]),
                             (THREE, [[0], [k], [0], [0]])):
        s = an.periodic_solution(v, lost)
        A, B = an.reduced_attitude_model(v, s)
        assert A.shape == (4, 4) and B.shape == (4, len(b_expected[0]))
        np.testing.assert_allclose(B, b_expected, rtol=1e-14)
        a = an.coupling_constant(v, s.yaw_rate, s.omega_sum)
        r, nz = s.yaw_rate, s.primary_axis[2]
        np.testing.assert_allclose(A, [[0, a, 0, 0], [-a, 0, 0, 0], [0, -nz, 0, r], [nz, 0, -r, 0]], rtol=1e-14)
        # Erratum 3: the corrected a-bar divides by I_xx^B, not I_zz^B.
        ip = v.prop_inertia[1]
        ixx, _, izz = v.inertia_total
        assert a == pytest.approx(((ixx - izz) * r - ip * s.omega_sum) / v.inertia_body[0], rel=1e-14)
        assert an.coupling_constant(v, r, s.omega_sum, as_printed=True) == pytest.approx(
            a * v.inertia_body[0] / v.inertia_body[2], rel=1e-14)


def test_exact_jacobian(v):
    # Two lost: the paper's model is exact.
    s2 = an.periodic_solution(v, TWO)
    d = an.model_difference(v, s2)
    assert d.a_relative < 1e-8 and d.b_relative < 1e-8
    # One / three lost: entries change by several per cent (docs/conventions.md: ~8 % and ~20 % of the paper's
    # entries; measured 7.5 % and 16.5 % relative to the exact entries).
    d1 = an.model_difference(v, an.periodic_solution(v, ONE))
    d3 = an.model_difference(v, an.periodic_solution(v, THREE))
    assert 0.03 < d1.a_max_entry_relative < 0.2
    assert 0.1 < d3.a_max_entry_relative < 0.4
    s3 = an.periodic_solution(v, THREE)
    Ae, Be = an.reduced_attitude_model(v, s3, exact=True)
    p, _, r = s3.omega_body
    nx, _, nz = s3.primary_axis
    assert Ae[3, 2] == pytest.approx(-r - p * nx / nz, rel=1e-6)
    # The exact Jacobian is the derivative of the simulator's dynamics.
    A_ex, _ = an.reduced_attitude_model(v, s3, exact=True, rigid_body="exact")
    assert A_ex[0, 1] == pytest.approx(Ae[0, 1] * v.inertia_body[0] / v.inertia_total[0], rel=1e-6)
    with pytest.raises(ValueError, match="rigid_body"):
        an.reduced_attitude_model(v, s3, rigid_body="nonsense", exact=True)


def test_controllability(v):
    for lost in (ONE, TWO, THREE):
        s = an.periodic_solution(v, lost)
        A, B = an.reduced_attitude_model(v, s)
        assert an.controllability_rank(A, B) == 4 and an.controllable(A, B)
        C = an.controllability_matrix(A, B)
        assert C.shape == (4, 4 * B.shape[1])
        c = an.uncontrollable_conditions(v, s)
        assert c.controllable
        if c.inputs == 1:
            assert abs(np.linalg.det(C)) == pytest.approx(abs(c.determinant_37), rel=1e-9)
        Ae, Be = an.extended_model(v, A, B)
        assert an.controllability_rank(Ae, Be) == Ae.shape[0]


def test_uncontrollable_configurations(v):
    s = an.periodic_solution(v, TWO)
    # (39): a-bar = 0 for I_zz^P = (I_xx^T - I_zz^T) r / omega_sum.
    ip = (v.inertia_total[0] - v.inertia_total[2]) * s.yaw_rate / s.omega_sum
    v39 = propfail.Vehicle(prop_inertia=(0.0, ip))
    s39 = an.periodic_solution(v39, TWO)
    A, B = an.reduced_attitude_model(v39, s39)
    assert an.controllability_rank(A, B) == 3
    assert not an.uncontrollable_conditions(v39, s39).controllable
    # (40): a-bar + r-bar = 0.
    izz = v.inertia_total[0] + v.inertia_body[0] - v.prop_inertia[1] * s.omega_sum / s.yaw_rate
    v40 = propfail.Vehicle(inertia_total=(3.2e-3, 3.2e-3, izz))
    s40 = an.periodic_solution(v40, TWO)
    A, B = an.reduced_attitude_model(v40, s40)
    assert an.controllability_rank(A, B) == 2
    c = an.uncontrollable_conditions(v40, s40)
    assert abs(c.a_bar + c.r_bar) < 1e-9 and not c.controllable
    # Erratum 4: the printed (41) does not give a-bar = 0, the sign-corrected one does.
    s3 = an.periodic_solution(v, THREE)
    w1, ip = s3.propeller_speeds[0], v.prop_inertia[1]
    dz = v.inertia_total[2] - v.inertia_total[0]
    assert abs(an.coupling_constant(v, ip * w1 / dz, w1)) > 1.0
    assert abs(an.coupling_constant(v, -ip * w1 / dz, w1)) < 1e-12


def test_input_map(v):
    M = an.input_map(ONE)
    np.testing.assert_array_equal(M, [[-0.5, -0.5], [0, 1], [0.5, -0.5], [0, 0]])
    np.testing.assert_array_equal(an.input_map(TWO), [[-0.5], [0], [0.5], [0]])
    np.testing.assert_array_equal(an.input_map(THREE), [[-1], [0], [0], [0]])


# ------------------------------------------------------------------------ Riccati / LQR


def _paper_ext(v, lost):
    s = an.periodic_solution(v, lost)
    A, B = an.reduced_attitude_model(v, s)
    Ae, Be = an.extended_model(v, A, B)
    Q, R = an.paper_costs(lost)
    return Ae, Be, Q, R


def _rel(a, b):
    return np.linalg.norm(a - b) / np.linalg.norm(b)


@pytest.mark.parametrize("lost", [ONE, TWO, THREE])
@pytest.mark.parametrize("exact", [False, True])
def test_paper_systems_against_scipy(v, lost, exact):
    s = an.periodic_solution(v, lost)
    A, B = an.reduced_attitude_model(v, s, exact=exact)
    Ae, Be = an.extended_model(v, A, B)
    Q, R = an.paper_costs(lost)
    assert Q.shape == Ae.shape and R.shape == (Be.shape[1],) * 2
    P = an.solve_care(Ae, Be, Q, R)
    assert _rel(P, scipy_linalg.solve_continuous_are(Ae, Be, Q, R)) < 1e-8
    K = an.lqr_gain(Ae, Be, Q, R)
    np.testing.assert_allclose(K, np.linalg.solve(R, Be.T @ P), rtol=1e-12, atol=1e-14)
    assert np.all(np.linalg.eigvals(Ae - Be @ K).real < 0)
    Ad, Bd = an.discretize(Ae, Be, an.PAPER_CONTROL_DT)
    expm = scipy_linalg.expm(np.block([[Ae, Be], [np.zeros((Be.shape[1], Ae.shape[0] + Be.shape[1]))]]) * 1e-3)
    np.testing.assert_allclose(Ad, expm[: Ae.shape[0], : Ae.shape[0]], rtol=1e-12, atol=1e-15)
    Pd = an.solve_dare(Ad, Bd, Q, R)
    assert _rel(Pd, scipy_linalg.solve_discrete_are(Ad, Bd, Q, R)) < 1e-8
    d = an.lqr(Ae, Be, Q, R, dt=1e-3)
    np.testing.assert_allclose(d.K, np.linalg.solve(R + Bd.T @ Pd @ Bd, Bd.T @ Pd @ Ad), rtol=1e-9, atol=1e-12)
    assert np.all(np.abs(np.linalg.eigvals(Ad - Bd @ d.K)) < 1)
    np.testing.assert_allclose(np.sort_complex(d.closed_loop_eigenvalues), np.sort_complex(np.linalg.eigvals(Ad - Bd @ d.K)),
                               rtol=1e-8, atol=1e-10)
    # Continuous and 1 kHz discrete gains differ by a few per cent (docs/conventions.md: ~2-3 %).
    assert _rel(d.K, K) < 0.1


def test_gains_stabilise_exact_linearisation(v):
    for lost in (ONE, TWO, THREE):
        s = an.periodic_solution(v, lost)
        Ae_x, Be_x = an.extended_model(v, *an.reduced_attitude_model(v, s, exact=True))
        K = an.lqr_gain(*_paper_ext(v, lost))
        assert np.all(np.linalg.eigvals(Ae_x - Be_x @ K).real < 0)


def test_zero_motor_cost_is_detectable(v):
    for lost in (ONE, TWO, THREE):
        Ae, Be, Q, R = _paper_ext(v, lost)
        assert an.controllability_rank(Ae.T, np.sqrt(Q).T) == Ae.shape[0]  # (Q^1/2, A_e) observable
        assert np.all(np.linalg.eigvalsh(an.solve_care(Ae, Be, Q, R)) > 0)


def _random_system(rng, n, m):
    A = rng.normal(size=(n, n))
    B = rng.normal(size=(n, m))
    L = rng.normal(size=(n, n))
    Q = L @ L.T + 0.1 * np.eye(n)
    Lr = rng.normal(size=(m, m))
    R = Lr @ Lr.T + np.eye(m)
    return A, B, Q, R


def _ctrb_conditioning(A, B):
    """sigma_min / sigma_max of the column-balanced controllability matrix."""
    n = A.shape[0]
    X, na, blocks = B / np.linalg.norm(B), np.linalg.norm(A), []
    for _ in range(n):
        blocks.append(X)
        X = A @ X / na
    s = np.linalg.svd(np.hstack(blocks), compute_uv=False)
    return s[n - 1] / s[0]


def _check_random(A, B, Q, R, discrete):
    """Returns the relative difference to scipy. Where the pair is nearly uncontrollable the
    Riccati equation is ill-conditioned and scipy itself is not a 1e-8 reference; there we assert
    instead that our residual is no worse than scipy's (or that both fail the 1e-8 check)."""
    ref = scipy_linalg.solve_discrete_are if discrete else scipy_linalg.solve_continuous_are
    ours = an.solve_dare if discrete else an.solve_care
    Ps = ref(A, B, Q, R)
    rs = an.riccati_residual(A, B, Q, R, Ps, discrete)
    try:
        P = ours(A, B, Q, R)
    except propfail.ConvergenceError:  # residual check failed: only acceptable where scipy fails it too
        assert rs > 1e-8
        return None
    ro = an.riccati_residual(A, B, Q, R, P, discrete)
    assert ro <= max(10 * rs, 1e-10)
    K = np.linalg.solve(R + B.T @ P @ B, B.T @ P @ A) if discrete else np.linalg.solve(R, B.T @ P)
    eig = np.linalg.eigvals(A - B @ K)
    assert (np.max(np.abs(eig)) < 1) if discrete else (np.max(eig.real) < 0)
    return _rel(P, Ps)


def test_random_systems_against_scipy():
    # Seeded: 400 random systems (n = 1..8, m = 1..3, A, B Gaussian, Q = L L^T + 0.1 I,
    # R = L_r L_r^T + I; discrete pairs by ZOH at 0.1 s). Those with a column-balanced
    # controllability matrix conditioned better than 1e-2 (about 70 %) must agree with scipy to
    # 1e-8 relative (measured worst over 3000: 1.6e-11); all must pass _check_random.
    rng = np.random.default_rng(20140531)
    strict = 0
    for trial in range(400):
        n, m = int(rng.integers(1, 9)), int(rng.integers(1, 4))
        A, B, Q, R = _random_system(rng, n, m)
        Ad, Bd = an.discretize(A, B, 0.1)
        well = _ctrb_conditioning(A, B) >= 1e-2
        for args, discrete in (((A, B, Q, R), False), ((Ad, Bd, Q, R), True)):
            rel = _check_random(*args, discrete)
            if well:
                assert rel is not None and rel < 1e-8, (trial, discrete, rel)
        strict += well
    assert strict > 200


def test_random_systems_hypothesis():
    hyp = pytest.importorskip("hypothesis")
    st = hyp.strategies

    @hyp.settings(max_examples=60, deadline=None, derandomize=True)
    @hyp.given(st.integers(0, 2**32 - 1), st.integers(1, 6), st.integers(1, 3))
    def check(seed, n, m):
        A, B, Q, R = _random_system(np.random.default_rng(seed), n, m)
        Ad, Bd = an.discretize(A, B, 0.1)
        well = _ctrb_conditioning(A, B) >= 1e-2
        for args, discrete in (((A, B, Q, R), False), ((Ad, Bd, Q, R), True)):
            rel = _check_random(*args, discrete)
            if well:
                assert rel is not None and rel < 1e-8

    check()


def test_unstabilisable_pair_raises():
    A = np.diag([1.0, -1.0])
    B = np.array([[0.0], [1.0]])
    Q, R = np.eye(2), np.eye(1)
    with pytest.raises(ValueError, match="not stabilisable"):
        an.solve_care(A, B, Q, R)
    with pytest.raises(ValueError, match="not stabilisable"):
        an.lqr_gain(A, B, Q, R)
    with pytest.raises(ValueError, match="not stabilisable"):
        an.solve_dare(np.diag([1.5, 0.5]), B, Q, R)
    assert not an.is_stabilisable(A, B)
    assert an.is_stabilisable(np.diag([-1.0, 1.0]), B)


def test_input_validation():
    A, B, Q, R = np.eye(2), np.ones((2, 1)), np.eye(2), np.eye(1)
    with pytest.raises(ValueError, match=r"A: expected a square"):
        an.solve_care(np.ones((2, 3)), B, Q, R)
    with pytest.raises(ValueError, match=r"B: expected shape \(2, m\)"):
        an.solve_care(A, np.ones((3, 1)), Q, R)
    with pytest.raises(ValueError, match=r"Q: expected shape \(2, 2\)"):
        an.solve_care(A, B, np.eye(3), R)
    with pytest.raises(ValueError, match=r"R: expected shape \(1, 1\)"):
        an.solve_dare(A, B, Q, np.eye(2))
    with pytest.raises(ValueError, match="Q: contains NaN"):
        an.solve_care(A, B, np.array([[1.0, np.nan], [np.nan, 1.0]]), R)
    with pytest.raises(ValueError, match="A: contains NaN"):
        an.controllability_rank(np.array([[np.nan, 0], [0, 1]]), B)
    with pytest.raises(ValueError, match="R"):
        an.solve_care(A, B, Q, -np.eye(1))
    with pytest.raises(ValueError, match="Q"):
        an.solve_care(A, B, np.array([[1.0, 1.0], [0.0, 1.0]]), R)
    with pytest.raises(ValueError, match="dt"):
        an.discretize(A, B, 0.0)
    with pytest.raises(ValueError, match="dt"):
        an.lqr_gain(A, B, Q, R, dt=-1.0)
    with pytest.raises(ValueError, match="A"):
        an.solve_care(np.ones(3), B, Q, R)
    with pytest.raises(ValueError, match="sigma_mot"):
        an.extended_model(0.0, A, B)
    with pytest.raises(TypeError):
        an.reduced_attitude_model(propfail.Vehicle(), {"forces": [1, 2, 3, 4]})
    # Lists are accepted.
    P = an.solve_care([[0.0]], [[1.0]], [[1.0]], [[1.0]])
    assert P[0, 0] == pytest.approx(1.0)


def test_paper_script_runs(tmp_path, capsys):
    from propfail import paper

    out = tmp_path / "fig3.png"
    assert paper.main(["--markdown", "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "| (57) f1 = f3 [N], two lost | 2.45 | 2.45 |" in text
    assert "(62) f1 [N], three lost | 5.37 | 5.37" in text
    try:
        import matplotlib  # noqa: F401

        assert out.exists() and out.stat().st_size > 10_000
    except ImportError:
        pass

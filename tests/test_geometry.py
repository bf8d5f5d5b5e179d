import numpy as np
import pytest

from phonation_sweep.physics.geometry import ChannelGeometry, FoldShape, surface
from phonation_sweep.physics.params import GeometryParams


@pytest.fixture(scope="module", params=["c1_refit", "shifted_constant", "keep_curvature"])
def geo(request):
    return ChannelGeometry.build(GeometryParams(shape=request.param), 64, 8)


def test_peak_is_H0_minus_gap(geo):
    x_peak, a_peak = geo.shape.peak()
    assert a_peak == pytest.approx(7.12e-3 - 0.25e-3, abs=1e-12)
    assert geo.H0 == pytest.approx(7.12e-3, abs=1e-12)
    assert geo.gap()[0] == pytest.approx(0.25e-3, abs=1e-12)


def test_c1_refit_is_smooth_at_joint_and_shifted_has_the_documented_step():
    xj = 7.1e-3
    for shape, step in (("c1_refit", 0.0), ("shifted_constant", 0.05e-3)):
        s = FoldShape.from_params(GeometryParams(shape=shape))
        jump = s.a(xj + 1e-12) - s.a(xj - 1e-12)
        assert abs(jump) == pytest.approx(step, abs=0.01e-3)
    s = FoldShape.from_params(GeometryParams(shape="c1_refit"))
    assert s.da(xj + 1e-12) == pytest.approx(s.da(xj - 1e-12), abs=1e-6)


@pytest.mark.parametrize("V", [(0.0, 0.0), (0.02, 1e-4), (-0.03, -2e-4)])
def test_extensions_join_the_moving_body_with_C1_continuity(geo, V):
    c = geo.coef
    L = geo.params.L
    for x0 in (0.0, L):
        left = surface(x0 - 1e-12, V[0], V[1], c)
        right = surface(x0 + 1e-12, V[0], V[1], c)
        assert left[0] == pytest.approx(right[0], abs=1e-10)
        assert left[1] == pytest.approx(right[1], abs=1e-6)
    # channel height equals H0 at inlet and outlet whatever the motion
    H = geo.height(V)
    assert H[0] == pytest.approx(geo.H0) and H[-1] == pytest.approx(geo.H0)


def test_phi_is_minus_dH_dV_and_Phi_its_integral(geo):
    V = np.array([0.01, 5e-5])
    e = 1e-7
    for j in range(2):
        d = np.zeros(2)
        d[j] = e
        fd = (geo.height(V + d) - geo.height(V - d)) / (2 * e)
        np.testing.assert_allclose(fd, -geo.phi[j], atol=1e-6)
    from scipy.integrate import quad
    from phonation_sweep.physics.geometry import basis
    L = geo.params.L
    for xk, Phik in zip(geo.x[::7], geo.Phi.T[::7]):
        for j in range(2):
            ref = quad(lambda s: basis(s, geo.coef)[j], geo.x[0], xk, points=[0.0, L], limit=200)[0]
            assert Phik[j] == pytest.approx(ref, rel=1e-9, abs=1e-15)


@pytest.mark.parametrize("eta", [1.1, 2.0, 5.0])
def test_separation_point_satisfies_eq8(geo, eta):
    V = (0.01, -3e-5)
    g, xm = geo.gap(V)
    xfs = geo.separation_point(V, eta)
    assert xfs > xm
    H = geo.H0 - surface(xfs, V[0], V[1], geo.coef)[0]
    assert H == pytest.approx(eta * g, rel=1e-9)


def test_gap_is_the_minimum_of_the_channel(geo):
    V = (0.04, 1e-4)
    g, xm = geo.gap(V)
    xs = np.linspace(-geo.params.L0, geo.params.L + geo.params.L2, 20001)
    H = geo.H0 - np.array([surface(x, V[0], V[1], geo.coef)[0] for x in xs])
    assert g == pytest.approx(H.min(), abs=1e-9)
    assert geo.glottal_area(V, 0.01) == pytest.approx(2 * 0.01 * g)


def test_hermite_basis_end_conditions_and_derivative():
    """The one Hermite basis: end values/slopes by construction, d/ds equal to a central difference."""
    from phonation_sweep.physics.geometry import hermite

    h0, h1 = np.array(hermite(0.0)), np.array(hermite(1.0))
    assert np.array_equal(h0[:4], [1, 0, 0, 0]) and np.array_equal(h1[:4], [0, 0, 1, 0])
    assert np.array_equal(h0[4:], [0, 1, 0, 0]) and np.array_equal(h1[4:], [0, 0, 0, 1])
    for s in (0.1, 0.37, 0.8):
        e = 1e-6
        fd = (np.array(hermite(s + e))[:4] - np.array(hermite(s - e))[:4]) / (2 * e)
        assert np.allclose(fd, np.array(hermite(s))[4:], atol=1e-8)
        assert abs(hermite(s)[0] + hermite(s)[2] - 1.0) < 1e-15      # h00 + h01 = 1


def _numpy_grid(L0, L, L2, x_peak, n_body, refine):
    """The grid's definition in numpy (the compiled make_grid must give these nodes bit for bit)."""
    d = L / n_body
    parts = [np.linspace(-L0, 0.0, max(int(np.ceil(L0 / d - 1e-9)), 1) + 1), np.linspace(0.0, L, n_body + 1),
             np.linspace(L, L + L2, max(int(np.ceil(L2 / d - 1e-9)), 1) + 1)]
    if refine > 1:
        lo, hi = max(x_peak - 0.1 * L, 0.0), min(x_peak + 0.1 * L, L)
        parts.append(np.linspace(lo, hi, int(np.ceil((hi - lo) / (d / refine))) + 1))
    x = np.unique(np.concatenate(parts))
    return x[np.concatenate(([True], np.diff(x) > 1e-12 * L))]


def test_compiled_grid_is_the_numpy_definition_bit_for_bit():
    """make_grid (one compiled call) against np.linspace / np.unique / the 1e-12 L filter, over
    lengths, extensions, resolutions and throat positions (the window clipped at 0 and at L)."""
    from phonation_sweep.physics.geometry import make_grid
    rng = np.random.default_rng(5)
    for _ in range(300):
        L = float(rng.uniform(5e-3, 12e-3))
        L0, L2 = (float(rng.uniform(0.02, 1.0)) * L for _ in range(2))
        n_body, refine = int(rng.choice([8, 16, 64, 100])), int(rng.choice([1, 2, 8, 16]))
        x_peak = float(rng.choice([0.0, L, 0.05 * L, rng.uniform(0.0, L)]))
        got = make_grid(L0, L, L2, x_peak, n_body, refine)
        np.testing.assert_array_equal(got, _numpy_grid(L0, L, L2, x_peak, n_body, refine))


def test_peak_and_its_radius_are_computed_once_and_are_not_fields():
    s = FoldShape.from_params(GeometryParams(shape="keep_curvature"))
    from dataclasses import fields
    assert s.peak() is s.peak() and s.peak() == s._find_peak()
    assert s.peak_radius() is s.peak_radius()
    assert [f.name for f in fields(s)] == ["pieces", "L"] and "_peak" not in repr(s)


@pytest.mark.parametrize("shape", ["c1_refit", "shifted_constant", "keep_curvature"])
def test_coefficient_vector_holds_what_its_indices_name(shape):
    """ChannelGeometry.build's coefficient vector, entry by entry, the very numbers it stands for."""
    from phonation_sweep.physics import geometry as g
    gp = GeometryParams(shape=shape, L=9.1e-3, L1_over_L=0.45, shape_scale=1.1)
    geo = ChannelGeometry.build(gp, 64, 8)
    s, c = geo.shape, geo.coef
    assert c.shape == (g.GC_SIZE,)
    expect = {g.GC_L0: gp.L0, g.GC_L: gp.L, g.GC_L2: gp.L2, g.GC_L1: gp.L1, g.GC_XJ: s.pieces[1, 0],
              g.GC_A1: s.pieces[0, 2], g.GC_B1: s.pieces[0, 3], g.GC_C1: s.pieces[0, 4], g.GC_A2: s.pieces[1, 2],
              g.GC_B2: s.pieces[1, 3], g.GC_C2: s.pieces[1, 4], g.GC_A0: float(s.a(0.0)), g.GC_DA0: float(s.da(0.0)),
              g.GC_AL: float(s.a(gp.L)), g.GC_DAL: float(s.da(gp.L)), g.GC_H0: s.peak()[1] + gp.gap}
    assert sorted(expect) == list(range(g.GC_SIZE))
    for i, v in expect.items():
        assert c[i] == v, i

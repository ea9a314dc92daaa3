"""fb.make_layered against `fbsdf make layered`, energy, bad stacks."""

import subprocess

import numpy as np
import pytest

import fourierbsdf as fb
from conftest import directions

GOLD = "conductor material=Au alpha=0.3"


def test_equals_cli(cli, tmp_path):
    """The same C++ with the same options: the table in memory evaluates exactly
    as the CLI's file (f32 coefficients both ways)."""
    path = tmp_path / "gold_layered.fbsdf"
    subprocess.run([cli, "make", "layered", "--layer", GOLD, "-o", str(path), "--quiet"],
                   check=True, capture_output=True, text=True)
    t = fb.make_layered([GOLD])
    ref = fb.load(path)
    assert isinstance(t, fb.Table)
    assert (t.node_count, t.max_order_d, t.channels) == (ref.node_count, ref.max_order_d,
                                                         ref.channels)
    assert t.info()["coefficients"] == ref.info()["coefficients"]
    assert t.report["stack"] and t.report["max_albedo"] <= 1.0
    rng = np.random.default_rng(11)
    wi = directions(rng, 4000, np.float64, upper=True)
    wo = directions(rng, 4000, np.float64, upper=True)
    a, b = fb.BSDF(t, dtype="float64"), fb.BSDF(ref, dtype="float64")
    va, vb = a.eval(wi, wo), b.eval(wi, wo)
    assert np.array_equal(va, vb)
    assert np.count_nonzero(va[:, 0]) > 3000
    assert np.array_equal(a.pdf(wi, wo), b.pdf(wi, wo))
    # the thread count does not change the table
    t1 = fb.make_layered((GOLD,), threads=1)
    assert np.array_equal(fb.BSDF(t1, dtype="float64").eval(wi, wo), va)


def test_coated_white_lambert_energy():
    """A rough dielectric (GGX 0.1, eta 1.5) over a white Lambert base, energy
    compensation off: its directional albedo at mu_i = 0.5, the integral of eval
    (f |cos|) over the upper hemisphere by the midpoint rule on a 2000 (mu_o) x 720
    (phi_o) grid, lies in (0.8, 1 + 5e-3] (it is 0.922: the single-scattering
    interface loses the rest); the grid's quadrature error is far below the 5e-3
    allowed (it agrees with the Fourier density's sample weight, which is the
    table's order-0 albedo, to 1e-5). The report's energy albedo over all incident nodes is
    <= 1 + 5e-3 too (make_layered fails above 1.005)."""
    t = fb.make_layered(["dielectric eta=1.5 alpha=0.1", "lambert albedo=1"], channels=1,
                        energy_compensation="off")
    assert 0.8 < t.report["max_albedo"] <= 1 + 5e-3
    assert not t.transmission
    b = fb.BSDF(t, dtype="float64")
    nm, nphi = 2000, 720
    mu = (np.arange(nm) + 0.5) / nm
    phi = (np.arange(nphi) + 0.5) / nphi * 2 * np.pi
    M, P = np.meshgrid(mu, phi, indexing="ij")
    st = np.sqrt(1 - M**2)
    wo = np.stack([st * np.cos(P), st * np.sin(P), M], -1).reshape(-1, 3)
    wi = np.tile([np.sqrt(0.75), 0.0, 0.5], (len(wo), 1))
    albedo = b.eval(wi, wo)[:, 0].sum() / nm * (2 * np.pi / nphi)
    assert 0.8 < albedo <= 1 + 5e-3, albedo
    # the Fourier density samples F / rho exactly: each weight is rho
    bf = fb.BSDF(t, dtype="float64", density="fourier")
    s = bf.sample(wi[:1000], np.random.default_rng(3).random((1000, 2)))
    assert np.all(s.valid) and np.all(s.reflection)
    assert np.allclose(s.weight[:, 0], albedo, rtol=0, atol=1e-5)


@pytest.mark.parametrize("layers, words", [
    (["plastic eta=1.5"], ["layer 1", "unknown kind 'plastic'"]),
    ([GOLD, "lambert albedo=0.5"], ["layer 2 (lambert)", "below an opaque layer"]),
    (["dielectric eta=1.5 alpha=0.1", "lambert albedo=0.5,1.2,0.5"],
     ["layer 2 (lambert)", "albedo"]),
    (["dielectric eta=1.5 alpha=0.1 color=red", "lambert albedo=0.5"],
     ["layer 1 (dielectric)", "unknown key 'color'"]),
    ([], ["no layers"]),
])
def test_bad_stack(layers, words):
    with pytest.raises(ValueError) as e:
        fb.make_layered(layers)
    for w in words:
        assert w in str(e.value), (w, str(e.value))


def test_bad_options():
    ok = ["lambert albedo=0.5"]
    with pytest.raises(ValueError, match="energy_compensation"):
        fb.make_layered(ok, energy_compensation="maybe")
    with pytest.raises(ValueError, match="nodes"):
        fb.make_layered(ok, nodes=7)
    with pytest.raises(ValueError, match="channels"):
        fb.make_layered(ok, channels=2)
    with pytest.raises(ValueError, match="tolerance"):
        fb.make_layered(ok, tolerance=0.0)
    with pytest.raises(ValueError, match="threads"):
        fb.make_layered(ok, threads=0)
    with pytest.raises(TypeError):
        fb.make_layered("lambert albedo=0.5")
    with pytest.raises(TypeError):
        fb.make_layered(["lambert albedo=0.5", 3])
    t = fb.make_layered(ok, energy_compensation="off", nodes=16, max_orders=8, channels=1)
    assert t.channels == 1 and t.node_count == 28  # 16 + 2, and 5 grazing nodes a side

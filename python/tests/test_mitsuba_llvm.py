"""The Mitsuba 3 plugin in the LLVM variant (llvm_ad_rgb): whole wavefronts
through the batched queries. Skipped where Mitsuba or an LLVM it accepts
(libLLVM >= 17, found through DRJIT_LIBLLVM_PATH) is missing."""

import numpy as np
import pytest

mi = pytest.importorskip("mitsuba")
dr = pytest.importorskip("drjit")

import fourierbsdf as fb  # noqa: E402
import fourierbsdf.mitsuba as fbm  # noqa: E402

from test_mitsuba import ALPHA, ETA, K, ROUGHCONDUCTOR, ROUGHDIELECTRIC, scene  # noqa: E402


@pytest.fixture(autouse=True)
def llvm_variant():
    try:
        mi.set_variant("llvm_ad_rgb")
    except Exception as e:  # no LLVM backend: Dr.Jit says why
        pytest.skip(f"llvm_ad_rgb is not available here: {e}")
    fbm.register()
    yield
    mi.set_variant("scalar_rgb")


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    d = tmp_path_factory.mktemp("mi_llvm")
    fb.make("conductor", alpha=ALPHA, eta=ETA, k=K, tolerance=1e-3).save(d / "c.fbsdf")
    fb.make("dielectric", alpha=ALPHA, eta=1.5, tolerance=1e-4).save(d / "d.fbsdf")
    return str(d / "c.fbsdf"), str(d / "d.fbsdf")


def test_llvm_render_conductor(files):
    """As test_mitsuba's conductor render, in llvm_ad_rgb: mean within 2 %,
    pixel RMSE within 1.2 x that of two seeds of roughconductor."""
    ref1 = np.array(mi.render(scene(ROUGHCONDUCTOR), seed=1))
    ref2 = np.array(mi.render(scene(ROUGHCONDUCTOR), seed=2))
    four = np.array(mi.render(scene({"type": "fourier", "filename": files[0]}), seed=3))
    mask = np.abs(ref1 - np.array([0.6, 0.7, 0.8])).max(axis=2) > 1e-6
    assert mask.sum() > 1500
    rmse = lambda x, y: float(np.sqrt(np.mean((x[mask] - y[mask]) ** 2)))  # noqa: E731
    rel = float(four[mask].mean() / ref1[mask].mean() - 1)
    print(f"llvm: mean {rel:+.4f}, RMSE fourier {rmse(four, ref1):.4g}, "
          f"seed vs seed {rmse(ref1, ref2):.4g}")
    assert abs(rel) < 0.02
    assert rmse(four, ref1) < 1.2 * rmse(ref1, ref2)


@pytest.mark.parametrize("mode", ["Radiance", "Importance"])
def test_llvm_wavefront_against_roughdielectric(files, mode):
    """One wavefront of 20000 incident directions over the whole sphere (both
    sides): the plugin's sample weights per lobe (reflection, transmission)
    average to roughdielectric's within 2 %, its eval at roughdielectric's
    samples matches to a median 0.5 %, and its own samples satisfy
    pdf(wo) == s.pdf and weight * pdf == eval lane by lane."""
    n = 20000
    rng = np.random.default_rng(7)
    wi = rng.normal(size=(n, 3))
    wi /= np.linalg.norm(wi, axis=1)[:, None]
    si = dr.zeros(mi.SurfaceInteraction3f, n)
    si.wi = mi.Vector3f(wi.T.astype(np.float32))
    ctx = mi.BSDFContext(getattr(mi.TransportMode, mode))
    u1 = mi.Float(rng.random(n).astype(np.float32))
    u2 = mi.Point2f(rng.random((2, n)).astype(np.float32))
    ref = mi.load_dict(ROUGHDIELECTRIC)
    four = mi.load_dict({"type": "fourier", "filename": files[1]})

    def lobe_means(b):
        bs, w = b.sample(ctx, si, u1, u2)
        w, p, wo = np.array(w)[0], np.array(bs.pdf), np.array(bs.wo)
        refl = (wo[2] * wi[:, 2] > 0) & (p > 0)
        trans = (wo[2] * wi[:, 2] < 0) & (p > 0)
        return w[refl].sum() / n, w[trans].sum() / n, bs, p

    r_refl, r_trans, rbs, rp = lobe_means(ref)
    f_refl, f_trans, fbs, fp = lobe_means(four)
    print(f"{mode}: reflection {f_refl:.4f} vs {r_refl:.4f}, "
          f"transmission {f_trans:.4f} vs {r_trans:.4f}")
    assert abs(f_refl / r_refl - 1) < 0.02 and abs(f_trans / r_trans - 1) < 0.02
    ok = rp > 0
    fr = np.array(ref.eval(ctx, si, rbs.wo))[0][ok]
    ff = np.array(four.eval(ctx, si, rbs.wo))[0][ok]
    assert np.median(np.abs(ff - fr) / np.maximum(fr, 1e-6)) < 0.005
    mine = fp > 0
    assert mine.mean() > 0.99
    f, p = four.eval_pdf(ctx, si, fbs.wo)
    assert np.array_equal(np.array(p)[mine], fp[mine])
    assert np.array_equal(np.array(four.pdf(ctx, si, fbs.wo))[mine], fp[mine])
    _, w = four.sample(ctx, si, u1, u2)
    assert np.allclose(np.array(w)[:, mine] * fp[mine], np.array(f)[:, mine],
                       rtol=1e-5, atol=1e-7)

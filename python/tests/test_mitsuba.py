"""The Mitsuba 3 plugin against Mitsuba's own roughconductor / roughdielectric
(scalar_rgb, path tracer, fixed seeds)."""

import numpy as np
import pytest

mi = pytest.importorskip("mitsuba")
mi.set_variant("scalar_rgb")

import fourierbsdf as fb  # noqa: E402
import fourierbsdf.mitsuba as fbm  # noqa: E402

fbm.register()


@pytest.fixture(autouse=True)
def scalar_variant():
    """Each test here runs in scalar_rgb (test_mitsuba_llvm.py switches)."""
    mi.set_variant("scalar_rgb")
    yield


ENV = [0.6, 0.7, 0.8]
ETA, K = [0.2, 0.9, 1.1], [3.9, 2.4, 2.2]   # conductor, per channel R G B
ALPHA = 0.3


def sensor(res, spp):
    return {
        "type": "perspective", "fov": 30,
        "to_world": mi.ScalarTransform4f().look_at(origin=[0, 0, 4.5], target=[0, 0, 0],
                                                   up=[0, 1, 0]),
        "film": {"type": "hdrfilm", "width": res, "height": res, "rfilter": {"type": "box"}},
        "sampler": {"type": "independent", "sample_count": spp},
    }


def scene(bsdf, res=64, spp=64):
    return mi.load_dict({
        "type": "scene",
        "integrator": {"type": "path", "max_depth": 8},
        "sensor": sensor(res, spp),
        "env": {"type": "constant", "radiance": {"type": "rgb", "value": ENV}},
        "light": {"type": "point", "position": [2, 3, 3],
                  "intensity": {"type": "rgb", "value": [20, 20, 20]}},
        "sphere": {"type": "sphere", "bsdf": bsdf},
    })


def compare(ref, fourier):
    """Renders ref twice (seeds 1, 2) and fourier once (seed 3); statistics on
    the sphere's pixels."""
    a = np.array(mi.render(scene(ref), seed=1))
    b = np.array(mi.render(scene(ref), seed=2))
    f = np.array(mi.render(scene(fourier), seed=3))
    env = np.array(ENV)
    mask = (np.abs(a - env).max(axis=2) > 1e-6) | (np.abs(b - env).max(axis=2) > 1e-6)
    assert mask.sum() > 1500
    rmse = lambda x, y: float(np.sqrt(np.mean((x[mask] - y[mask]) ** 2)))  # noqa: E731
    rel_mean = float(f[mask].mean() / a[mask].mean() - 1)
    r = dict(rel_mean=rel_mean, rel_mean_ab=float(b[mask].mean() / a[mask].mean() - 1),
             rmse_fa=rmse(f, a), rmse_fb=rmse(f, b), rmse_ab=rmse(a, b),
             mean_a=float(a[mask].mean()), pixels=int(mask.sum()))
    print(" ".join(f"{k}={v:.4g}" for k, v in r.items()))
    return r


@pytest.fixture(scope="module")
def conductor_file(tmp_path_factory):
    p = tmp_path_factory.mktemp("mi") / "conductor.fbsdf"
    fb.make("conductor", alpha=ALPHA, eta=ETA, k=K, tolerance=1e-3).save(p)
    return str(p)


@pytest.fixture(scope="module")
def dielectric_file(tmp_path_factory):
    p = tmp_path_factory.mktemp("mi") / "dielectric.fbsdf"
    # 1e-4, the projector's automatic tolerance for dielectrics: at 1e-3 the
    # truncation loses about 1 % of the sphere's mean
    fb.make("dielectric", alpha=ALPHA, eta=1.5, tolerance=1e-4).save(p)
    return str(p)


ROUGHCONDUCTOR = {"type": "roughconductor", "distribution": "ggx", "alpha": ALPHA,
                  "eta": {"type": "rgb", "value": ETA}, "k": {"type": "rgb", "value": K}}
ROUGHDIELECTRIC = {"type": "roughdielectric", "distribution": "ggx", "alpha": ALPHA,
                   "int_ior": 1.5, "ext_ior": 1.0}


def test_render_conductor(conductor_file):
    r = compare(ROUGHCONDUCTOR, {"type": "fourier", "filename": conductor_file})
    assert abs(r["rel_mean"]) < 0.02
    assert r["rmse_fa"] < 1.2 * r["rmse_ab"] and r["rmse_fb"] < 1.2 * r["rmse_ab"]


def test_render_conductor_fourier_density(conductor_file):
    r = compare(ROUGHCONDUCTOR, {"type": "fourier", "filename": conductor_file,
                                 "density": "fourier"})
    assert abs(r["rel_mean"]) < 0.02
    assert r["rmse_fa"] < 1.2 * r["rmse_ab"] and r["rmse_fb"] < 1.2 * r["rmse_ab"]


def test_render_dielectric(dielectric_file):
    """Transmission both ways through a glass sphere: mean within 2 %, pixel
    RMSE within 1.3 x that of two seeds of roughdielectric."""
    r = compare(ROUGHDIELECTRIC, {"type": "fourier", "filename": dielectric_file})
    assert abs(r["rel_mean"]) < 0.02
    assert r["rmse_fa"] < 1.3 * r["rmse_ab"] and r["rmse_fb"] < 1.3 * r["rmse_ab"]


def light_scene(bsdf, spp=512, res=48):
    """A glass sphere over a diffuse floor lit by a spherical area light, for
    Mitsuba's light tracer (ptracer): every path starts at the light, so the
    BSDF is queried in importance transport mode."""
    return mi.load_dict({
        "type": "scene",
        "integrator": {"type": "ptracer", "max_depth": 8},
        "sensor": sensor(res, spp),
        "light": {"type": "sphere", "radius": 0.6,
                  "to_world": mi.ScalarTransform4f().translate([1.2, 1.5, 2.5]),
                  "emitter": {"type": "area", "radiance": {"type": "rgb", "value": [8, 8, 8]}}},
        "floor": {"type": "rectangle", "bsdf": {"type": "diffuse"},
                  "to_world": mi.ScalarTransform4f().translate([0, 0, -1.5]).scale(3)},
        "sphere": {"type": "sphere", "bsdf": bsdf},
    })


def test_light_tracer_dielectric(dielectric_file):
    """Importance transport in a renderer: the light tracer's image of the
    glass sphere and its caustic with `fourier` against roughdielectric.
    The image mean of one render of `fourier` within 5 % of the mean of two of
    roughdielectric (the caustic makes the mean noisy: about 1.2 % per render
    here, so 5 % is about 3.5 standard deviations of the difference; a wrong
    eta^2 scale in importance mode changes the transmitted light by a factor
    2.25); pixel RMSE within 1.25 x that of two seeds of roughdielectric."""
    ref = [np.array(mi.render(light_scene(ROUGHDIELECTRIC), seed=s)) for s in (1, 2)]
    four = [np.array(mi.render(light_scene({"type": "fourier", "filename": dielectric_file}),
                               seed=3))]
    mask = (ref[0].max(axis=2) > 0) | (ref[1].max(axis=2) > 0)
    assert mask.sum() > 1500
    rmse = lambda x, y: float(np.sqrt(np.mean((x[mask] - y[mask]) ** 2)))  # noqa: E731
    mean_r = np.mean([r[mask].mean() for r in ref])
    mean_f = np.mean([f[mask].mean() for f in four])
    rmse_rr, rmse_fr = rmse(ref[0], ref[1]), rmse(four[0], ref[0])
    print(f"ptracer: mean fourier / roughdielectric - 1 = {mean_f / mean_r - 1:+.4f}, "
          f"RMSE fourier vs roughdielectric {rmse_fr:.4g}, seed vs seed {rmse_rr:.4g}")
    assert abs(mean_f / mean_r - 1) < 0.05
    assert rmse_fr < 1.25 * rmse_rr


def _si(wi):
    si = mi.SurfaceInteraction3f()
    si.wi = mi.Vector3f(*wi)
    return si


@pytest.mark.parametrize("mode", ["Radiance", "Importance"])
def test_pointwise_against_roughdielectric(dielectric_file, mode):
    """eval of the plugin against Mitsuba's roughdielectric on both sides, in
    both transport modes (the eta^2 radiance scale), within the table's error
    (the largest near grazing incidence, where the node spline interpolates)."""
    ref = mi.load_dict(ROUGHDIELECTRIC)
    four = mi.load_dict({"type": "fourier", "filename": dielectric_file})
    ctx = mi.BSDFContext(getattr(mi.TransportMode, mode))
    rng = np.random.default_rng(2)
    errors = []
    for _ in range(100):
        wi = rng.normal(size=3)
        wi /= np.linalg.norm(wi)
        # directions in the lobe, from Mitsuba's own sampler; errors relative to
        # the largest value of the eight (the table's tolerance is relative to
        # the peak of its row of incidence)
        pairs = []
        for _k in range(8):
            bs, _w = ref.sample(ctx, _si(wi), float(rng.random()), mi.Point2f(*rng.random(2)))
            if bs.pdf > 0:
                pairs.append((np.array(ref.eval(ctx, _si(wi), bs.wo)),
                              np.array(four.eval(ctx, _si(wi), bs.wo))))
        if not pairs:
            continue
        peak = max(a.max() for a, _b in pairs)
        errors.append(max(float(np.abs(a - b).max()) for a, b in pairs) / peak)
    errors = np.array(errors)
    print(f"{mode}: error / lobe peak: median {np.median(errors):.2g}, "
          f"95 % {np.quantile(errors, 0.95):.2g}, max {errors.max():.2g}")
    assert np.median(errors) < 0.01 and np.quantile(errors, 0.95) < 0.05 and errors.max() < 0.1


def test_plugin_sample_eval_pdf(dielectric_file, conductor_file):
    ctx = mi.BSDFContext()
    for path in (dielectric_file, conductor_file):
        four = mi.load_dict({"type": "fourier", "filename": path})
        rng = np.random.default_rng(4)
        n_ok = 0
        for _ in range(300):
            wi = rng.normal(size=3)
            wi /= np.linalg.norm(wi)
            if path == conductor_file:
                wi[2] = abs(wi[2])
            si = _si(wi)
            bs, w = four.sample(ctx, si, 0.5, mi.Point2f(*rng.random(2)))
            if not bs.pdf > 0:
                continue
            n_ok += 1
            f, p = four.eval_pdf(ctx, si, bs.wo)
            assert p == bs.pdf and four.pdf(ctx, si, bs.wo) == bs.pdf
            assert np.allclose(np.array(w) * bs.pdf, np.array(f), rtol=1e-5, atol=1e-7)
            assert np.allclose(np.array(four.eval(ctx, si, bs.wo)), np.array(f))
            refl = wi[2] * bs.wo[2] > 0
            assert bs.sampled_component == (0 if refl else 1)
            assert bs.eta == pytest.approx(1.0 if refl else (1.5 if wi[2] > 0 else 1 / 1.5))
        assert n_ok > 250
    d = mi.load_dict({"type": "fourier", "filename": dielectric_file})
    c = mi.load_dict({"type": "fourier", "filename": conductor_file})
    F = mi.BSDFFlags
    assert d.flags() & F.GlossyTransmission and d.flags() & F.BackSide
    assert c.flags() & F.GlossyReflection and not c.flags() & F.GlossyTransmission
    assert not c.flags() & F.BackSide


def test_bad_plugin_input(tmp_path):
    with pytest.raises(Exception, match="filename"):
        mi.load_dict({"type": "fourier"})
    junk = tmp_path / "junk.fbsdf"
    junk.write_bytes(b"garbage" * 20)
    with pytest.raises(Exception, match="unknown file format"):
        mi.load_dict({"type": "fourier", "filename": str(junk)})


def test_unsupported_variant():
    try:
        mi.set_variant("scalar_spectral")
        with pytest.raises(NotImplementedError, match="scalar_rgb"):
            fbm.register()
    finally:
        mi.set_variant("scalar_rgb")

"""Made dielectric tables, lobe by lobe, against an independent implementation:
Mitsuba 3's roughdielectric (scalar_rgb, TransportMode.Importance).

Conventions (docs/api.md, docs/python.md): Mitsuba's si.wi is the table's wi
and its eval's wo the table's wo, both pointing away from the surface in the
local frame; both return f * |cos theta_o|. Mitsuba's int_ior is the index
below the surface (z < 0), the table's eta; wi.z < 0 queries the same
interface from inside, as the table's bottom side. Importance mode leaves out
the eta^2 radiance scale of transmission, as the table's eval does. GGX only:
for Beckmann, Mitsuba's Smith term is a rational fit where the project's model
(build/analytic.hpp) takes the exact erf form.

Per lobe (reflection top, transmission top->bottom, reflection bottom,
transmission bottom->top) random pairs uniform in solid angle with both
|cos| in [0.3, 1] (fixed seed), where Mitsuba's value is > 0; a pair's error
is |table - mitsuba| / max(mitsuba, 1e-3 P), P the largest Mitsuba value
of the lobe from wi over its mirror or refracted direction and 16 fixed
directions (the measure of fbsdf make --check, build/model_check.hpp), and
under the plain |table - mitsuba| / mitsuba (check plain). Asserted under
both: the median within 1 % and the 90th percentile within 5 %.
"""

import numpy as np
import pytest

mi = pytest.importorskip("mitsuba")
mi.set_variant("scalar_rgb")

import fourierbsdf as fb  # noqa: E402

LOBES = ["reflection top", "transmission top->bottom", "reflection bottom",
         "transmission bottom->top"]
PAIRS = 1500


def _directions(rng, n, sign):
    z = sign * (0.3 + 0.7 * rng.random(n))
    phi = 2 * np.pi * rng.random(n)
    s = np.sqrt(1 - z * z)
    return np.stack([s * np.cos(phi), s * np.sin(phi), z], axis=1)


def lobe_errors(alpha, eta, pairs=PAIRS):
    table = fb.make("dielectric", alpha=alpha, eta=eta)   # the automatic tolerance
    b = fb.BSDF(table, dtype="float64")
    ref = mi.load_dict({"type": "roughdielectric", "distribution": "ggx", "alpha": alpha,
                        "int_ior": eta, "ext_ior": 1.0})
    ctx = mi.BSDFContext(mi.TransportMode.Importance)
    si = mi.SurfaceInteraction3f()

    def mitsuba(wi, wo):
        si.wi = mi.Vector3f(*wi)
        return float(ref.eval(ctx, si, mi.Vector3f(*wo))[1])

    fixed = np.array([[np.sqrt(1 - z * z) * np.cos(p), np.sqrt(1 - z * z) * np.sin(p), z]
                      for z in (0.35, 0.6, 0.8, 0.95) for p in np.arange(4) * np.pi / 2 + 0.3])
    out = {}
    for lobe, name in enumerate(LOBES):
        rng = np.random.default_rng(31 + lobe)
        s_i = 1.0 if lobe < 2 else -1.0
        s_o = 1.0 if lobe in (0, 3) else -1.0
        wi = _directions(rng, pairs, s_i)
        wo = _directions(rng, pairs, s_o)
        table_v = b.eval(wi, wo)[:, 1]
        rel, pure = [], []
        for k in range(pairs):
            m = mitsuba(wi[k], wo[k])
            if not m > 0:
                continue
            if s_i == s_o:
                probes = [np.array([-wi[k, 0], -wi[k, 1], wi[k, 2]])]
            else:
                r = 1 / eta if s_i > 0 else eta                 # n_i / n_t
                x, y = -wi[k, 0] * r, -wi[k, 1] * r
                h = x * x + y * y
                probes = [np.array([x, y, s_o * np.sqrt(1 - h)])] if h < 1 else []
            probes += list(fixed * np.array([1, 1, s_o]))
            peak = max(mitsuba(wi[k], p) for p in probes)
            d = abs(table_v[k] - m)
            rel.append(d / max(m, 1e-3 * peak))
            pure.append(d / m)
        rel, pure = np.array(rel), np.array(pure)
        out[name] = dict(pairs=len(rel), median=float(np.median(rel)),
                         p90=float(np.quantile(rel, 0.9)), pure_median=float(np.median(pure)),
                         pure_p90=float(np.quantile(pure, 0.9)))
    return out


@pytest.mark.parametrize("alpha,eta", [(0.3, 1.5), (0.5, 1.33)])
def test_dielectric_lobes_against_roughdielectric(alpha, eta):
    errors = lobe_errors(alpha, eta)
    for name, e in errors.items():
        print(f"ggx alpha {alpha} eta {eta} {name:26s} median {e['median']:.4f} "
              f"p90 {e['p90']:.4f} over {e['pairs']} pairs (|t - m| / m: median "
              f"{e['pure_median']:.4f} p90 {e['pure_p90']:.4f})")
    for name, e in errors.items():
        assert e["pairs"] > 300, name
        assert e["median"] <= 0.01, (name, e)
        assert e["p90"] <= 0.05, (name, e)
        assert e["pure_median"] <= 0.01, (name, e)
        assert e["pure_p90"] <= 0.05, (name, e)

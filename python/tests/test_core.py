"""The package against the C++ tool, sample/pdf/eval consistency, bad input."""

import pathlib
import subprocess

import numpy as np
import pytest

import fourierbsdf as fb
from conftest import ROOT, directions

SHARED_GOLD = ROOT.parent / "shared" / "data" / "roughgold_alpha_0.2.bsdf"


def _tables(tmp_path, gold, glass, aniso):
    out = {}
    for name, t in (("gold", gold), ("glass", glass), ("aniso", aniso)):
        p = tmp_path / f"{name}.fbsdf"
        t.save(p)
        out[name] = p
    if SHARED_GOLD.is_file():
        out["shared_roughgold"] = SHARED_GOLD
    return out


def _run(cli, cmd, path, lines):
    r = subprocess.run([cli, cmd, str(path)], input="\n".join(lines) + "\n", text=True,
                       capture_output=True, check=True)
    return r.stdout.splitlines()


def test_values_equal_cli(cli, tmp_path, gold, glass, aniso):
    """eval / pdf / sample of BSDF(t, dtype='float64') print exactly what
    `fbsdf eval` and `fbsdf sample` print (same code, BSDF<double>, %.9g)."""
    rng = np.random.default_rng(7)
    n = 3000
    for name, path in _tables(tmp_path, gold, glass, aniso).items():
        t = fb.load(path)
        b = fb.BSDF(t, dtype="float64")
        wi = directions(rng, n, np.float64)
        wo = directions(rng, n, np.float64)
        wo[: n // 2, 2] = np.abs(wo[: n // 2, 2]) * np.sign(wi[: n // 2, 2])  # half reflection
        lines = [" ".join("%.17g" % x for x in np.r_[a, c]) for a, c in zip(wi, wo)]
        got = _run(cli, "eval", path, lines)
        v, p = b.eval_pdf(wi, wo)
        v2, p2 = b.eval(wi, wo), b.pdf(wi, wo)
        assert np.array_equal(v, v2) and np.array_equal(p, p2), name
        C = t.channels
        mine = [" ".join(["%.9g" % x for x in v[k, :C]] + ["%.9g" % p[k]]) for k in range(n)]
        assert got == mine, name
        assert np.count_nonzero(p) > n // 4, name

        u = rng.random((n, 2))
        lines = [" ".join("%.17g" % x for x in np.r_[a, c]) for a, c in zip(wi, u)]
        got = _run(cli, "sample", path, lines)
        s = b.sample(wi, u)
        mine = []
        for k in range(n):
            if not s.valid[k]:
                mine.append(" ".join(["0"] * (4 + C)))
            else:
                mine.append(" ".join("%.9g" % x for x in
                                     np.r_[s.wo[k], s.pdf[k], s.weight[k, :C]]))
        assert got == mine, name


@pytest.mark.parametrize("dtype", ["float32", "float64"])
@pytest.mark.parametrize("density", ["grid", "fourier"])
@pytest.mark.parametrize("which", ["gold", "glass", "aniso"])
def test_sample_pdf_eval_consistent(dtype, density, which, request):
    t = request.getfixturevalue(which)
    b = fb.BSDF(t, dtype=dtype, density=density)
    assert b.density == density and fb.BSDF(t).density == "grid"
    assert fb.BSDF(t, grid=False).density == "fourier"
    rng = np.random.default_rng(11)
    n = 100_000
    wi = directions(rng, n, b.dtype, upper=None if t.transmission else True)
    u = rng.random((n, 2)).astype(b.dtype)
    s = b.sample(wi, u)
    assert s.valid.mean() > 0.999
    v = s.valid
    assert np.array_equal(b.pdf(wi[v], s.wo[v]), s.pdf[v])          # bit for bit
    f = b.eval(wi[v], s.wo[v])
    eps = np.finfo(b.dtype).eps
    assert np.allclose(s.weight[v] * s.pdf[v][:, None], f, rtol=4 * eps, atol=0)
    assert np.array_equal(s.reflection[v], (wi[v, 2] * s.wo[v, 2]) > 0)
    # invalid samples are zeros
    assert not s.wo[~v].any() and not s.pdf[~v].any() and not s.weight[~v].any()


def test_threads_give_same_bits(gold):
    rng = np.random.default_rng(3)
    wi, wo = directions(rng, 50_000, upper=True), directions(rng, 50_000, upper=True)
    one, two = fb.BSDF(gold, threads=1), fb.BSDF(gold, threads=2)
    assert np.array_equal(one.eval(wi, wo), two.eval(wi, wo))
    u = rng.random((50_000, 2)).astype(np.float32)
    assert all(np.array_equal(a, c) for a, c in zip(one.sample(wi, u), two.sample(wi, u)))


def test_load_threads_give_same_table(tmp_path, aniso):
    p = tmp_path / "aniso.fbsdf"
    aniso.save(p)  # no GRID section: each load builds the grid
    one, three = fb.load(p, threads=1), fb.load(p, threads=3)
    assert one.info()["memory_bytes"] == three.info()["memory_bytes"]
    rng = np.random.default_rng(5)
    wi, wo = directions(rng, 20_000, upper=True), directions(rng, 20_000, upper=True)
    a, b = fb.BSDF(one), fb.BSDF(three)
    assert np.array_equal(a.pdf(wi, wo), b.pdf(wi, wo))
    u = rng.random((20_000, 2)).astype(np.float32)
    assert all(np.array_equal(x, y) for x, y in zip(a.sample(wi, u), b.sample(wi, u)))
    with pytest.raises(ValueError):
        fb.load(p, threads=-1)


def test_batch_throughput(gold):
    """A batch eval costs at most 1.5x the single-threaded C++ loop per query
    (best of 3 each; the batch may use threads)."""
    rng = np.random.default_rng(5)
    n = 300_000
    wi, wo = directions(rng, n, upper=True), directions(rng, n, upper=True)
    b = fb.BSDF(gold)
    import time
    batch, ref = [], []
    for _ in range(3):
        t0 = time.perf_counter()
        b.eval(wi, wo)
        batch.append(1e9 * (time.perf_counter() - t0) / n)
        ref.append(b.time_eval(wi, wo))
    print(f"batch eval {min(batch):.0f} ns/query, C++ loop {min(ref):.0f} ns/query")
    assert min(batch) <= 1.5 * min(ref)


def test_table_api(tmp_path, gold, glass, aniso):
    assert gold.channels == 3 and glass.channels == 1
    assert gold.isotropic and not aniso.isotropic
    assert gold.eta == 1.0 and abs(glass.eta - 1.5) < 1e-6
    assert gold.nodes.dtype == np.float32 and len(gold.nodes) == gold.node_count
    i = gold.info()
    assert i["nodes"] == gold.node_count and i["channels"] == 3
    assert i["front_reflection"] and not i["back_reflection"] and not i["front_transmission"]
    g = glass.info()
    assert all(g[k] for k in ("front_reflection", "front_transmission", "back_reflection",
                              "back_transmission"))
    assert "conductor" in gold.report["model"]
    for ext, fmt in ((".fbsdf", None), (".bsdf", None), (".f16.fbsdf", "fbsdf")):
        p = tmp_path / ("t" + ext)
        gold.save(p, format=fmt, precision="f16" if ext.startswith(".f16") else "f32")
        back = fb.load(p)
        assert back.node_count == gold.node_count and back.channels == 3
    rng = np.random.default_rng(1)
    wi, wo = directions(rng, 1000, upper=True), directions(rng, 1000, upper=True)
    back = fb.load(tmp_path / "t.fbsdf")
    assert np.array_equal(fb.BSDF(back).eval(wi, wo), fb.BSDF(gold).eval(wi, wo))
    lam = fb.make("lambert", albedo=[0.2, 0.4, 0.6])
    v = fb.BSDF(lam, dtype="float64").eval(np.array([[0, 0, 1.0]]), np.array([[0, 0, 1.0]]))
    assert np.allclose(v[0], np.array([0.2, 0.4, 0.6]) / np.pi, rtol=2e-3)
    mono = fb.make("conductor", material="Au", alpha=0.3, channels=1)
    mv = fb.BSDF(mono).eval(wi, wo)
    assert np.array_equal(mv[:, 0], mv[:, 1]) and np.array_equal(mv[:, 0], mv[:, 2])
    r = fb.BSDF(glass).radiance_scale(np.array([[0, 0, 1], [0, 0, -1], [0, 0, 1]], np.float32),
                                      np.array([[0, 0, -1], [0, 0, 1], [0, 0, 1]], np.float32))
    assert np.allclose(r, [1 / 1.5**2, 1.5**2, 1.0])


def test_bad_input(tmp_path, gold):
    b = fb.BSDF(gold)
    ok = np.tile(np.array([0, 0, 1], np.float32), (4, 1))
    with pytest.raises(TypeError, match="dtype float32"):
        b.eval(ok.astype(np.float64), ok)
    with pytest.raises(TypeError, match="numpy array"):
        b.eval([[0, 0, 1]], ok)
    with pytest.raises(ValueError, match=r"shape \(N, 3\)"):
        b.eval(np.zeros((4, 2), np.float32), ok)
    with pytest.raises(ValueError, match=r"shape \(N, 3\)"):
        b.pdf(np.zeros(3, np.float32), ok)
    with pytest.raises(ValueError, match="same number of rows"):
        b.eval(ok, ok[:3])
    with pytest.raises(ValueError, match=r"shape \(N, 2\)"):
        b.sample(ok, np.zeros((4, 3), np.float32))
    bad = ok.copy()
    bad[2, 1] = np.nan
    with pytest.raises(ValueError, match=r"wo\[2\]: not a finite number"):
        b.eval(ok, bad)
    with pytest.raises(ValueError, match=r"wi\[2\]"):
        b.sample(bad, np.zeros((4, 2), np.float32))
    u = np.zeros((4, 2), np.float32)
    u[1, 0] = np.inf
    with pytest.raises(ValueError, match=r"u\[1\]"):
        b.sample(ok, u)
    # non-contiguous views are accepted
    big = np.tile(np.array([0, 0, 1, 0, 0, 1], np.float32), (4, 1))
    assert np.array_equal(b.eval(big[:, :3], big[:, 3:]), b.eval(ok, ok))
    # zero-length directions are not an error: black, as in C++
    assert not b.eval(np.zeros((1, 3), np.float32), ok[:1]).any()
    with pytest.raises(ValueError, match="dtype"):
        fb.BSDF(gold, dtype="float16")
    with pytest.raises(TypeError):
        fb.BSDF("gold.fbsdf")

    # broken files: the library's message names the file
    with pytest.raises(fb.Error, match="missing.fbsdf"):
        fb.load(tmp_path / "missing.fbsdf")
    junk = tmp_path / "junk.bsdf"
    junk.write_bytes(b"not a table at all" * 10)
    with pytest.raises(fb.Error, match="unknown file format"):
        fb.load(junk)
    good = tmp_path / "g.fbsdf"
    gold.save(good)
    data = good.read_bytes()
    for cut in (12, len(data) // 2, len(data) - 3):
        p = tmp_path / f"cut{cut}.fbsdf"
        p.write_bytes(data[:cut])
        with pytest.raises(fb.Error, match=str(p.name)):
            fb.load(p)
    flipped = bytearray(data)
    flipped[len(data) // 2] ^= 0xFF
    p = tmp_path / "flipped.fbsdf"
    p.write_bytes(bytes(flipped))
    with pytest.raises(fb.Error):
        fb.load(p)
    assert issubclass(fb.Error, RuntimeError)

    with pytest.raises(ValueError, match="unknown model"):
        fb.make("plastic")
    with pytest.raises(ValueError, match="unexpected argument 'albedo'"):
        fb.make("conductor", albedo=0.3)
    with pytest.raises(ValueError, match="unknown 'Xx'"):
        fb.make("conductor", material="Xx")
    with pytest.raises(ValueError, match="positive"):
        fb.make("dielectric", alpha=-1)
    with pytest.raises(ValueError, match="other than 1"):
        fb.make("dielectric", eta=1.0)
    with pytest.raises(ValueError, match="give both"):
        fb.make("conductor", eta=1.2)
    with pytest.raises(ValueError, match="floor"):
        fb.make("lambert", floor=2.0)
    with pytest.raises(ValueError, match="format"):
        gold.save(tmp_path / "x.fbsdf", format="png")
    with pytest.raises(TypeError, match="layers\\[0\\]"):
        fb.make_layered([gold])


def test_plot_lobe(tmp_path, gold, glass):
    import matplotlib
    matplotlib.use("Agg")
    for name, t, mu in (("gold", gold, 0.7), ("glass", glass, 0.6), ("glass_below", glass, -0.5)):
        out = tmp_path / f"{name}.png"
        fig = fb.plot_lobe(t, mu_i=mu, out=out)
        assert out.stat().st_size > 10_000
        assert len(fig.axes) >= 2
    img = fb.plot.hemisphere_image(gold, 0.7, size=33)
    assert np.nanmax(img) > 0 and np.isnan(img[0, 0, 0])
    with pytest.raises(ValueError):
        fb.plot_lobe(gold, mu_i=1.5)


def test_make_floor():
    """floor is fbsdf make --floor: a larger floor of the per-pair reference
    keeps fewer coefficients (the weak pairs are cut against more)."""
    kw = dict(alpha=0.3, eta=1.5, nodes=24, tolerance=1e-3)
    fine = fb.make("dielectric", floor=0.0, **kw).info()["coefficients"]
    default = fb.make("dielectric", **kw).info()["coefficients"]
    coarse = fb.make("dielectric", floor=1.0, **kw).info()["coefficients"]
    assert fine >= default > coarse

"""Mitsuba 3 plugin: a BSDF of type "fourier" that renders a fourierbsdf table.

    import mitsuba as mi
    mi.set_variant("scalar_rgb")                # or "llvm_ad_rgb"
    import fourierbsdf.mitsuba
    fourierbsdf.mitsuba.register()
    bsdf = {"type": "fourier", "filename": "gold.fbsdf"}  # optional: "density": "fourier"

Properties: `filename` (a table file, resolved with Mitsuba's file resolver),
`density` ("grid", the default: the table's own sampling grid, as
fbsdf::BSDF(table); "fourier": the two-step Fourier density, docs/sampling.md),
`grid` (bool, the older spelling: true "grid", false "fourier"). A table
object can also be passed directly with `register(...)`'s companion
`table_bsdf(table)`.

Variants (SUPPORTED_VARIANTS): `scalar_rgb`, where Mitsuba calls a Python BSDF
once per query, and `llvm_ad_rgb`, where it calls it once per wavefront of
queries: the plugin hands the whole wavefront to the batched C++ queries
(threads, GIL released). A Python plugin can read a wavefront's values only
when Dr.Jit evaluates loops and virtual calls one step at a time, so for the
JIT variant register() turns off Dr.Jit's symbolic loops and calls
(JitFlag.SymbolicLoops, JitFlag.SymbolicCalls) for the whole process. The
spectral and monochrome variants need spectra the RGB tables do not hold, and
cuda_* is untested: register() raises NotImplementedError for them.

Conventions (both sides checked against Mitsuba's roughconductor and
roughdielectric, python/tests/test_mitsuba.py): Mitsuba's local frame has z
along the shading normal and `si.wi` pointing away from the surface, as the
table's wi; `eval` returns f * |cos theta_o| (the table's value), `sample`
returns (BSDFSample3f, f * |cos theta_o| / pdf). In radiance transport mode
transmission is multiplied by 1/eta^2 (wi outside) or eta^2 (wi inside) as
Mitsuba's roughdielectric does; importance mode leaves it unscaled.
bs.eta is 1 for reflection and eta / (1/eta) for transmission from the
outside / inside.
"""

from __future__ import annotations

import os

import numpy as np

from . import BSDF as _BSDF, Table as _Table, load as _load

__all__ = ["register", "table_bsdf", "SUPPORTED_VARIANTS"]

SCALAR_VARIANTS = ("scalar_rgb",)
JIT_VARIANTS = ("llvm_ad_rgb",)
SUPPORTED_VARIANTS = SCALAR_VARIANTS + JIT_VARIANTS

_registered = {}


def _setup(bsdf, mi, props, table):
    """What both plugin classes hold: the table, its BSDF and Mitsuba flags."""
    BSDFFlags = mi.BSDFFlags
    if table is None:
        if "filename" not in props:
            raise ValueError('fourier: the property "filename" is required')
        filename = str(props["filename"])
        resolver = (mi.file_resolver() if hasattr(mi, "file_resolver")
                    else mi.Thread.thread().file_resolver())
        resolved = str(resolver.resolve(filename))
        table = _load(resolved if os.path.exists(resolved) else filename)
    density = str(props["density"]) if "density" in props else None
    grid = bool(props["grid"]) if "grid" in props else None
    bsdf.table = table
    bsdf.filename = table.name
    bsdf._bsdf = _BSDF(table, grid=grid, density=density)
    bsdf._eta = float(table.eta)
    info = table.info()
    bsdf._trans = info["front_transmission"] or info["back_transmission"]
    sides = BSDFFlags.FrontSide
    if info["back_reflection"] or info["back_transmission"]:
        sides = sides | BSDFFlags.BackSide
    refl_flags = BSDFFlags.GlossyReflection | sides
    trans_flags = BSDFFlags.GlossyTransmission | sides | BSDFFlags.NonSymmetric
    if not table.isotropic:
        refl_flags = refl_flags | BSDFFlags.Anisotropic
        trans_flags = trans_flags | BSDFFlags.Anisotropic
    # component 0: reflection, 1: transmission (when the table has it)
    comps = [refl_flags] + ([trans_flags] if bsdf._trans else [])
    flags = comps[0]
    for c in comps[1:]:
        flags = flags | c
    bsdf.m_components = comps
    bsdf.m_flags = flags
    bsdf._refl_type = int(BSDFFlags.GlossyReflection)
    bsdf._trans_type = int(BSDFFlags.GlossyTransmission)
    # radiance scale of transmission with wi outside / inside
    bsdf._scale_out = 1.0 / (bsdf._eta * bsdf._eta)
    bsdf._scale_in = bsdf._eta * bsdf._eta


def _enabled(bsdf, mi, ctx, reflection):
    """Whether ctx asks for the component of a reflection / transmission."""
    if reflection:
        return ctx.is_enabled(mi.BSDFFlags.GlossyReflection, 0)
    return bsdf._trans and ctx.is_enabled(mi.BSDFFlags.GlossyTransmission, 1)


def _base_class(mi):
    """What both variants' plugins share: construction and Mitsuba's
    housekeeping methods (a table has no differentiable parameters)."""

    class FourierBase(mi.BSDF):
        def __init__(self, props, table=None):
            mi.BSDF.__init__(self, props)
            _setup(self, mi, props, table)

        def traverse(self, callback):
            pass

        def parameters_changed(self, keys):
            pass

        def to_string(self):
            return (f"FourierBSDF[filename={self.filename!r}, eta={self._eta:g}, "
                    f"density={self._bsdf.density}]")

    return FourierBase


def _make_class(mi):
    """The scalar variant's plugin: one query per call."""

    class FourierBSDF(_base_class(mi)):
        def __init__(self, props, table=None):
            super().__init__(props, table)
            self._q = self._bsdf._b  # the scalar entry points eval1, pdf1, eval_pdf1, sample1

        def _scale(self, ctx, wiz, reflection):
            if reflection or ctx.mode != mi.TransportMode.Radiance:
                return 1.0
            return self._scale_out if wiz > 0 else self._scale_in

        def sample(self, ctx, si, sample1, sample2, active=True):
            wi = si.wi
            bs = mi.BSDFSample3f()
            r = self._q.sample1(wi[0], wi[1], wi[2], sample2[0], sample2[1])
            valid, refl, x, y, z, pdf = r[0], r[1], r[2], r[3], r[4], r[5]
            if not (active and valid and pdf > 0 and _enabled(self, mi, ctx, refl)):
                bs.pdf = 0.0
                return bs, mi.Color3f(0.0)
            bs.wo = mi.Vector3f(x, y, z)
            bs.pdf = pdf
            if refl:
                bs.eta = 1.0
                bs.sampled_type = self._refl_type
                bs.sampled_component = 0
            else:
                bs.eta = self._eta if wi[2] > 0 else 1.0 / self._eta
                bs.sampled_type = self._trans_type
                bs.sampled_component = 1
            k = self._scale(ctx, wi[2], refl)
            return bs, mi.Color3f(r[6] * k, r[7] * k, r[8] * k)

        def eval(self, ctx, si, wo, active=True):
            wi = si.wi
            refl = wi[2] * wo[2] > 0
            if not (active and _enabled(self, mi, ctx, refl)):
                return mi.Color3f(0.0)
            v = self._q.eval1(wi[0], wi[1], wi[2], wo[0], wo[1], wo[2])
            k = self._scale(ctx, wi[2], refl)
            return mi.Color3f(v[0] * k, v[1] * k, v[2] * k)

        def pdf(self, ctx, si, wo, active=True):
            wi = si.wi
            if not (active and _enabled(self, mi, ctx, wi[2] * wo[2] > 0)):
                return 0.0
            return self._q.pdf1(wi[0], wi[1], wi[2], wo[0], wo[1], wo[2])

        def eval_pdf(self, ctx, si, wo, active=True):
            wi = si.wi
            refl = wi[2] * wo[2] > 0
            if not (active and _enabled(self, mi, ctx, refl)):
                return mi.Color3f(0.0), 0.0
            r = self._q.eval_pdf1(wi[0], wi[1], wi[2], wo[0], wo[1], wo[2])
            k = self._scale(ctx, wi[2], refl)
            return mi.Color3f(r[0] * k, r[1] * k, r[2] * k), r[3]

    return FourierBSDF


def _make_jit_class(mi):
    """The JIT variant's plugin: one wavefront of queries per call, as numpy
    arrays through the batched queries (Dr.Jit evaluates the wavefront's
    inputs when they are read; register() makes loops and calls evaluated)."""

    def lanes(*arrays):
        return max(a.shape[0] for a in arrays)

    def dirs(v, n=None):
        # mi.Vector3f of N lanes (or one, broadcast) -> (N, 3) float32
        a = np.asarray(v, dtype=np.float32).reshape(3, -1).T
        return np.ascontiguousarray(a if n is None else np.broadcast_to(a, (n, 3)))

    def mask(m, n):
        return np.broadcast_to(np.asarray(m, dtype=bool).reshape(-1), (n,))

    def color(v):
        v = np.ascontiguousarray(v.T)
        return mi.Color3f(mi.Float(v[0]), mi.Float(v[1]), mi.Float(v[2]))

    class FourierBSDF(_base_class(mi)):
        def _keep(self, ctx, wiz, refl, active):
            """Lanes whose component ctx asks for, and their radiance scale."""
            on_r = _enabled(self, mi, ctx, True)
            on_t = _enabled(self, mi, ctx, False)
            keep = active & np.where(refl, on_r, on_t)
            scale = np.ones(refl.shape, dtype=np.float32)
            if ctx.mode == mi.TransportMode.Radiance:
                scale = np.where(refl, 1.0, np.where(wiz > 0, self._scale_out,
                                                      self._scale_in)).astype(np.float32)
            return keep, scale

        def _pair(self, si, wo, active):
            wi, w = dirs(si.wi), dirs(wo)
            n = lanes(wi, w)
            wi, w = dirs(si.wi, n), dirs(wo, n)
            return wi, w, mask(active, n)

        def eval(self, ctx, si, wo, active=True):
            wi, w, act = self._pair(si, wo, active)
            keep, k = self._keep(ctx, wi[:, 2], wi[:, 2] * w[:, 2] > 0, act)
            v = self._bsdf.eval(wi, w) * (k * keep)[:, None]
            return color(v)

        def pdf(self, ctx, si, wo, active=True):
            wi, w, act = self._pair(si, wo, active)
            keep, _ = self._keep(ctx, wi[:, 2], wi[:, 2] * w[:, 2] > 0, act)
            return mi.Float(np.where(keep, self._bsdf.pdf(wi, w), 0.0).astype(np.float32))

        def eval_pdf(self, ctx, si, wo, active=True):
            wi, w, act = self._pair(si, wo, active)
            keep, k = self._keep(ctx, wi[:, 2], wi[:, 2] * w[:, 2] > 0, act)
            v, p = self._bsdf.eval_pdf(wi, w)
            return (color(v * (k * keep)[:, None]),
                    mi.Float(np.where(keep, p, 0.0).astype(np.float32)))

        def sample(self, ctx, si, sample1, sample2, active=True):
            wi = dirs(si.wi)
            u = np.asarray(sample2, dtype=np.float32).reshape(2, -1).T
            n = max(wi.shape[0], u.shape[0])
            wi = dirs(si.wi, n)
            u = np.ascontiguousarray(np.broadcast_to(u, (n, 2)))
            act = mask(active, n)
            s = self._bsdf.sample(wi, u)
            refl = s.reflection
            keep, k = self._keep(ctx, wi[:, 2], refl, act)
            keep = keep & s.valid & (s.pdf > 0)
            bs = mi.BSDFSample3f()
            wo = np.where(keep[:, None], s.wo, 0.0).astype(np.float32).T
            bs.wo = mi.Vector3f(mi.Float(wo[0]), mi.Float(wo[1]), mi.Float(wo[2]))
            bs.pdf = mi.Float(np.where(keep, s.pdf, 0.0).astype(np.float32))
            eta = np.where(refl, 1.0, np.where(wi[:, 2] > 0, self._eta, 1.0 / self._eta))
            bs.eta = mi.Float(eta.astype(np.float32))
            bs.sampled_type = mi.UInt32(np.where(refl, self._refl_type,
                                                 self._trans_type).astype(np.uint32))
            bs.sampled_component = mi.UInt32(np.where(refl, 0, 1).astype(np.uint32))
            return bs, color(s.weight * (k * keep)[:, None])

    return FourierBSDF


def register(name: str = "fourier") -> None:
    """Register the BSDF plugin `name` (default "fourier") with Mitsuba 3 for the
    current variant (set it with mi.set_variant first; see SUPPORTED_VARIANTS).
    In a JIT variant this turns off Dr.Jit's symbolic loops and calls for the
    process (see the module's documentation)."""
    import mitsuba as mi

    variant = mi.variant()
    if variant is None:
        raise RuntimeError("fourierbsdf.mitsuba.register: set a Mitsuba variant first "
                           "(mi.set_variant('scalar_rgb'))")
    if variant not in SUPPORTED_VARIANTS:
        raise NotImplementedError(
            f"fourierbsdf.mitsuba: variant {variant!r} is not supported (supported: "
            f"{', '.join(SUPPORTED_VARIANTS)}): the tables hold RGB (or one channel), "
            f"not spectra, and the CUDA variants are untested")
    cls = _registered.get(variant)
    if cls is None:
        if variant in JIT_VARIANTS:
            import drjit as dr

            dr.set_flag(dr.JitFlag.SymbolicLoops, False)
            dr.set_flag(dr.JitFlag.SymbolicCalls, False)
            cls = _make_jit_class(mi)
        else:
            cls = _make_class(mi)
        _registered[variant] = cls
    mi.register_bsdf(name, lambda props: cls(props))


def table_bsdf(table: _Table, density: str = "grid"):
    """A Mitsuba BSDF object of an in-memory table (register() first, same
    variant); density as the property of that name."""
    import mitsuba as mi

    cls = _registered.get(mi.variant())
    if cls is None:
        raise RuntimeError("fourierbsdf.mitsuba.table_bsdf: call register() first")
    props = mi.Properties("fourier")
    props["density"] = str(density)
    return cls(props, table=table)

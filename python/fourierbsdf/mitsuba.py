"""Mitsuba 3 plugin: a BSDF of type "fourier" that renders a fourierbsdf table.

    import mitsuba as mi
    mi.set_variant("scalar_rgb")
    import fourierbsdf.mitsuba
    fourierbsdf.mitsuba.register()
    bsdf = {"type": "fourier", "filename": "gold.fbsdf"}      # optional: "grid": True

Properties: `filename` (a table file, resolved with Mitsuba's file resolver),
`grid` (bool, default False: the grid sampler of docs/sampling.md instead of
the exact Fourier density). A table object can also be passed directly with
`register(...)`'s companion `table_bsdf(table)`.

Variants: the scalar RGB variant (`scalar_rgb`). Mitsuba calls a Python BSDF
once per query there; the JIT variants (llvm_*, cuda_*) trace Python plugins
symbolically and the spectral ones need spectra the RGB tables do not hold:
`register()` raises NotImplementedError for them.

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

from . import BSDF as _BSDF, Table as _Table, load as _load

__all__ = ["register", "SUPPORTED_VARIANTS"]

SUPPORTED_VARIANTS = ("scalar_rgb",)

_registered = {}


def _make_class(mi):
    BSDFFlags = mi.BSDFFlags

    class FourierBSDF(mi.BSDF):
        def __init__(self, props, table=None):
            mi.BSDF.__init__(self, props)
            if table is None:
                if "filename" not in props:
                    raise ValueError('fourier: the property "filename" is required')
                filename = str(props["filename"])
                resolver = (mi.file_resolver() if hasattr(mi, "file_resolver")
                            else mi.Thread.thread().file_resolver())
                resolved = str(resolver.resolve(filename))
                table = _load(resolved if os.path.exists(resolved) else filename)
            use_grid = bool(props["grid"]) if "grid" in props else False
            self.table = table
            self.filename = table.name
            self._bsdf = _BSDF(table, grid=use_grid)
            self._q = self._bsdf._b  # the scalar entry points eval1, pdf1, eval_pdf1, sample1
            self._eta = float(table.eta)
            info = table.info()
            self._refl = info["front_reflection"] or info["back_reflection"]
            self._trans = info["front_transmission"] or info["back_transmission"]
            sides = BSDFFlags.FrontSide
            if info["back_reflection"] or info["back_transmission"]:
                sides = sides | BSDFFlags.BackSide
            refl_flags = BSDFFlags.GlossyReflection | sides
            trans_flags = BSDFFlags.GlossyTransmission | sides | BSDFFlags.NonSymmetric
            if not table.isotropic:
                refl_flags = refl_flags | BSDFFlags.Anisotropic
                trans_flags = trans_flags | BSDFFlags.Anisotropic
            # component 0: reflection, 1: transmission (when the table has it)
            comps = [refl_flags] + ([trans_flags] if self._trans else [])
            flags = comps[0]
            for c in comps[1:]:
                flags = flags | c
            self.m_components = comps
            self.m_flags = flags
            self._refl_type = int(BSDFFlags.GlossyReflection)
            self._trans_type = int(BSDFFlags.GlossyTransmission)
            # radiance scale of transmission with wi outside / inside
            self._scale_out = 1.0 / (self._eta * self._eta)
            self._scale_in = self._eta * self._eta

        # -- helpers --------------------------------------------------------
        def _enabled(self, ctx, reflection):
            if reflection:
                return ctx.is_enabled(BSDFFlags.GlossyReflection, 0)
            return self._trans and ctx.is_enabled(BSDFFlags.GlossyTransmission, 1)

        def _scale(self, ctx, wiz, reflection):
            if reflection or ctx.mode != mi.TransportMode.Radiance:
                return 1.0
            return self._scale_out if wiz > 0 else self._scale_in

        # -- mi.BSDF interface ----------------------------------------------
        def sample(self, ctx, si, sample1, sample2, active=True):
            wi = si.wi
            bs = mi.BSDFSample3f()
            r = self._q.sample1(wi[0], wi[1], wi[2], sample2[0], sample2[1])
            valid, refl, x, y, z, pdf = r[0], r[1], r[2], r[3], r[4], r[5]
            if not (active and valid and pdf > 0 and self._enabled(ctx, refl)):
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
            if not (active and self._enabled(ctx, refl)):
                return mi.Color3f(0.0)
            v = self._q.eval1(wi[0], wi[1], wi[2], wo[0], wo[1], wo[2])
            k = self._scale(ctx, wi[2], refl)
            return mi.Color3f(v[0] * k, v[1] * k, v[2] * k)

        def pdf(self, ctx, si, wo, active=True):
            wi = si.wi
            if not (active and self._enabled(ctx, wi[2] * wo[2] > 0)):
                return 0.0
            return self._q.pdf1(wi[0], wi[1], wi[2], wo[0], wo[1], wo[2])

        def eval_pdf(self, ctx, si, wo, active=True):
            wi = si.wi
            refl = wi[2] * wo[2] > 0
            if not (active and self._enabled(ctx, refl)):
                return mi.Color3f(0.0), 0.0
            r = self._q.eval_pdf1(wi[0], wi[1], wi[2], wo[0], wo[1], wo[2])
            k = self._scale(ctx, wi[2], refl)
            return mi.Color3f(r[0] * k, r[1] * k, r[2] * k), r[3]

        def traverse(self, callback):
            pass

        def parameters_changed(self, keys):
            pass

        def to_string(self):
            return (f"FourierBSDF[filename={self.filename!r}, eta={self._eta:g}, "
                    f"grid={self._bsdf.grid}]")

    return FourierBSDF


def register(name: str = "fourier") -> None:
    """Register the BSDF plugin `name` (default "fourier") with Mitsuba 3 for the
    current variant (set it with mi.set_variant first; see SUPPORTED_VARIANTS)."""
    import mitsuba as mi

    variant = mi.variant()
    if variant is None:
        raise RuntimeError("fourierbsdf.mitsuba.register: set a Mitsuba variant first "
                           "(mi.set_variant('scalar_rgb'))")
    if variant not in SUPPORTED_VARIANTS:
        raise NotImplementedError(
            f"fourierbsdf.mitsuba: variant {variant!r} is not supported (supported: "
            f"{', '.join(SUPPORTED_VARIANTS)}): the plugin queries one direction pair per "
            f"call, as Mitsuba's scalar RGB variant calls it")
    cls = _registered.get(variant)
    if cls is None:
        cls = _registered[variant] = _make_class(mi)
    mi.register_bsdf(name, lambda props: cls(props))


def table_bsdf(table: _Table, grid: bool = False):
    """A Mitsuba BSDF object of an in-memory table (register() first, same variant)."""
    import mitsuba as mi

    cls = _registered.get(mi.variant())
    if cls is None:
        raise RuntimeError("fourierbsdf.mitsuba.table_bsdf: call register() first")
    props = mi.Properties("fourier")
    props["grid"] = bool(grid)
    return cls(props, table=table)

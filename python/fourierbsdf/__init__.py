"""fourierbsdf: tabulated Fourier-basis BSDFs from Python.

    import fourierbsdf as fb
    t = fb.make("conductor", material="Au", alpha=0.2)   # or fb.load("gold.fbsdf")
    # or fb.make_layered(["dielectric eta=1.5 alpha=0.1", "lambert albedo=0.5"])
    b = fb.BSDF(t)                                        # float32; BSDF(t, dtype="float64")
    v = b.eval(wi, wo)          # (N, 3) arrays of directions -> (N, 3) R G B of f * |wo.z|
    p = b.pdf(wi, wo)           # (N,), per unit solid angle of wo
    s = b.sample(wi, u)         # u (N, 2) in [0, 1): s.wo, s.pdf, s.weight, s.valid, s.reflection

Conventions are the C++ library's (docs/api.md): local frame with z the normal,
wi and wo both point away from the surface, eval is f * |wo.z| without the
eta^2 radiance scaling (BSDF.radiance_scale gives it). docs/python.md has the
whole API.
"""

from __future__ import annotations

import os
from typing import NamedTuple

import numpy as np

from . import _core

__all__ = ["Error", "Table", "BSDF", "Sample", "load", "make", "make_layered", "plot_lobe",
           "__version__"]

__version__ = _core.version

#: Raised by the C++ library (a file that fails a check, a model without a
#: valid table). A subclass of RuntimeError; the message is the library's.
Error = _core.Error

_MODELS = ("lambert", "conductor", "dielectric")


class Table:
    """A loaded or made table (immutable). Use `load` or `make` to get one."""

    __slots__ = ("_t", "report")

    def __init__(self, core_table, report=None):
        if not isinstance(core_table, _core.Table):
            raise TypeError("use fourierbsdf.load(path) or fourierbsdf.make(...) to get a Table")
        self._t = core_table
        #: for a table from `make` / `make_layered`: the report (model or stack, errors), else None
        self.report = report

    channels = property(lambda self: self._t.channels, doc="1 (Y) or 3 (Y, R, B)")
    nodes = property(lambda self: self._t.nodes(), doc="the node cosines (float32 array)")
    node_count = property(lambda self: self._t.node_count)
    eta = property(lambda self: self._t.eta, doc="interior (z<0) over exterior (z>0) index")
    isotropic = property(lambda self: self._t.isotropic)
    max_order_s = property(lambda self: self._t.max_order_s)
    max_order_d = property(lambda self: self._t.max_order_d)
    name = property(lambda self: self._t.name)
    metadata = property(lambda self: self._t.metadata)

    @property
    def transmission(self) -> bool:
        """True when the table stores transmission (eta != 1)."""
        return self.eta != 1.0

    def info(self) -> dict:
        """What `fbsdf info --json` reports of the table in memory."""
        return self._t.info()

    def save(self, path, format: str | None = None, precision: str = "f32",
             sampling_tables: bool = False) -> None:
        """Write the table: format 'fbsdf' or 'scatfun' (default from the path:
        .bsdf is SCATFUN, anything else .fbsdf), precision 'f32' or 'f16' (.fbsdf)."""
        path = os.fspath(path)
        if format is None:
            format = "scatfun" if path.endswith(".bsdf") else "fbsdf"
        self._t.save(path, format, precision, bool(sampling_tables))

    def __repr__(self):
        kind = "isotropic" if self.isotropic else "anisotropic"
        return (f"<fourierbsdf.Table {self.name!r}: {kind}, {self.node_count} nodes, "
                f"orders K={self.max_order_s} md={self.max_order_d}, {self.channels} channel(s), "
                f"eta={self.eta:g}>")


def load(path, keep_f16: bool = True, threads: int = 0) -> Table:
    """Load a SCATFUN (v1, v2) or .fbsdf file. Raises fourierbsdf.Error naming the
    file and field on a broken file, FileNotFoundError-like Error when unreadable.
    threads: what the load may use (LoadOptions::threads): 0 takes two where the
    machine has two or more cores, 1 keeps it on the calling thread; the table is
    the same either way."""
    return Table(_core.load(os.fspath(path), bool(keep_f16), int(threads)))


def make(model: str, **params) -> Table:
    """Project an analytic model onto the Fourier basis, as `fbsdf make` does
    (docs/make.md), in memory.

    model 'lambert':    albedo (one value or 3; default 0.5)
    model 'conductor':  alpha | alpha_u + alpha_v (default 0.1), material ('Au', 'Ag', 'Al',
                        'Cu', 'Cr', 'mirror') | eta + k (one value or 3 each), two_sided,
                        distribution ('ggx', 'beckmann')
    model 'dielectric': alpha (default 0.1), eta (interior over exterior, default 1.5),
                        distribution
    all:                tolerance (default automatic: 1e-3, dielectric 2e-5), floor (of the
                        per-pair truncation reference, default 1e-2, dielectric 1e-4:
                        fbsdf make --floor),
                        nodes (0: automatic), max_order_s, max_order_d, channels (3; dielectric 1)
    """
    if model not in _MODELS:
        raise ValueError(f"unknown model {model!r} (expected lambert, conductor, dielectric)")
    core, report = _core.make(model, dict(params))
    return Table(core, report)


def make_layered(layers, nodes: int = 0, max_orders: int = 0, tolerance: float = 1e-3,
                 channels: int = 3, threads: int | None = None,
                 energy_compensation: str = "off") -> Table:
    """A layered material by adding-doubling, as `fbsdf make layered` does
    (docs/layered.md), in memory.

    layers: a list (or tuple) of specs, top (where light comes from) to bottom, each the text of
    one `--layer SPEC`:
        "dielectric eta=1.5 alpha=0.1 [distribution=ggx|beckmann]"
        "conductor material=Au|Ag|Al|Cu|Cr alpha=0.3"  or  "conductor eta=R,G,B k=R,G,B alpha=.."
        "lambert albedo=R,G,B"  or  "lambert albedo=A"
        "medium tau=0.5 albedo=R,G,B [g=0.5]"
    A conductor or lambert layer is opaque and must be last; a medium cannot be last.

    nodes:      zenith quadrature nodes over both hemispheres (even, 8 .. 512; the table
                has nodes + 2); 0: automatic (12 / narrowest alpha)
    max_orders: cap on the Fourier orders md (the CLI's --max-orders 0,D); 0: automatic
    tolerance:  per-pair truncation error, as fbsdf make (default 1e-3)
    channels:   3 (Y, R, B) or 1 (Y)
    threads:    threads for the orders (None: all cores)
    energy_compensation: 'off' (the default) or 'on': put back what single-scattering
        interfaces lose (docs/layered.md section 5)

    The computation runs without the GIL. A bad spec or stack raises ValueError with the
    library's message, which names the layer and the key. t.report holds the report.
    """
    if not isinstance(layers, (list, tuple)):
        raise TypeError(f"make_layered: layers: expected a list of str, got "
                        f"{type(layers).__name__}")
    for i, spec in enumerate(layers):
        if not isinstance(spec, str):
            raise TypeError(f"make_layered: layers[{i}]: expected a str, got "
                            f"{type(spec).__name__}")
    if threads is None:
        threads = 0
    elif int(threads) < 1:
        raise ValueError("make_layered: threads must be >= 1 (or None: all cores)")
    core, report = _core.make_layered(list(layers), int(nodes), int(max_orders),
                                      float(tolerance), int(channels), int(threads),
                                      str(energy_compensation))
    return Table(core, report)


class Sample(NamedTuple):
    wo: np.ndarray          # (N, 3) unit directions, zeros where not valid
    pdf: np.ndarray         # (N,) per unit solid angle, == BSDF.pdf(wi, wo)
    weight: np.ndarray      # (N, 3) eval / pdf (no radiance scaling)
    valid: np.ndarray       # (N,) bool
    reflection: np.ndarray  # (N,) bool: wo on the side of wi


_DTYPES = {"float32": np.float32, "float64": np.float64}


class BSDF:
    """Queries of a table: eval, pdf, eval_pdf, sample, radiance_scale.

    dtype 'float32' (the default path, as fbsdf::BSDF<float>) or 'float64'
    (fbsdf::BSDF<double>); the arrays passed in must have that dtype.
    density: the density of sample() and pdf() (docs/sampling.md): 'grid',
    the table's own sampling grid (the default, as fbsdf::BSDF(table)), or
    'fourier', the two-step Fourier density (pdf = F / rho where the table is
    proved non-negative; slower where tables ring). grid=True / grid=False are
    the older spellings of 'grid' / 'fourier'. threads: threads per batch
    call (None: all cores for large batches, 1 for small ones). The batch
    calls release the GIL.
    """

    def __init__(self, table: Table, dtype="float32", grid=None, threads=None, density=None):
        if not isinstance(table, Table):
            raise TypeError(f"BSDF: expected a fourierbsdf.Table, got {type(table).__name__}")
        key = np.dtype(dtype).name if not isinstance(dtype, str) else dtype
        if key not in _DTYPES:
            raise ValueError(f"BSDF: dtype must be 'float32' or 'float64', got {dtype!r}")
        self.table = table
        self.dtype = np.dtype(_DTYPES[key])
        if density is None:
            density = "grid" if grid is None or grid else "fourier"
        elif density not in ("grid", "fourier"):
            raise ValueError(f"BSDF: density must be 'grid' or 'fourier', got {density!r}")
        elif grid is not None and bool(grid) != (density == "grid"):
            raise ValueError(f"BSDF: grid={grid!r} contradicts density={density!r}")
        self.threads = 0 if threads is None else int(threads)
        if self.threads < 0:
            raise ValueError("BSDF: threads must be >= 1 (or None)")
        self._b = _core.BSDF(table._t, density == "fourier")
        # what the queries use: 'fourier' also for a table without a grid
        self.density = self._b.density()
        self.grid = self.density == "grid"
        sfx = "f32" if key == "float32" else "f64"
        self._eval = getattr(self._b, "eval_" + sfx)
        self._pdf = getattr(self._b, "pdf_" + sfx)
        self._eval_pdf = getattr(self._b, "eval_pdf_" + sfx)
        self._sample = getattr(self._b, "sample_" + sfx)
        self._scale = getattr(self._b, "radiance_scale_" + sfx)
        self._time_eval = getattr(self._b, "time_eval_" + sfx)

    @property
    def isa(self) -> str:
        """Which copy of the query code runs: 'avx2' or 'default'."""
        return self._b.isa()

    def _arr(self, x, name, cols):
        if not isinstance(x, np.ndarray):
            raise TypeError(f"{name}: expected a numpy array of shape (N, {cols}), "
                            f"got {type(x).__name__}")
        if x.dtype != self.dtype:
            raise TypeError(f"{name}: expected dtype {self.dtype.name} (this BSDF's dtype), got "
                            f"{x.dtype.name}; convert with np.asarray({name}, np.{self.dtype.name})"
                            f" or make BSDF(table, dtype={x.dtype.name!r})")
        if x.ndim != 2 or x.shape[1] != cols:
            raise ValueError(f"{name}: expected shape (N, {cols}), got {x.shape}")
        return np.ascontiguousarray(x)

    def _pair(self, wi, wo, second="wo", cols=3):
        wi = self._arr(wi, "wi", 3)
        wo = self._arr(wo, second, cols)
        if wi.shape[0] != wo.shape[0]:
            raise ValueError(f"wi and {second}: expected the same number of rows, got "
                             f"{wi.shape[0]} and {wo.shape[0]}")
        return wi, wo

    def eval(self, wi, wo) -> np.ndarray:
        """f * |wo.z| per channel, (N, 3) R G B (a mono table repeats its value)."""
        wi, wo = self._pair(wi, wo)
        return self._eval(wi, wo, self.threads)

    def pdf(self, wi, wo) -> np.ndarray:
        """Density of sample() per unit solid angle of wo, (N,)."""
        wi, wo = self._pair(wi, wo)
        return self._pdf(wi, wo, self.threads)

    def eval_pdf(self, wi, wo):
        """(eval, pdf) in one pass."""
        wi, wo = self._pair(wi, wo)
        return self._eval_pdf(wi, wo, self.threads)

    def sample(self, wi, u) -> Sample:
        """Importance-sample wo for each wi with the uniform numbers u (N, 2)."""
        wi, u = self._pair(wi, u, "u", 2)
        return Sample(*self._sample(wi, u, self.threads))

    def radiance_scale(self, wi, wo) -> np.ndarray:
        """1 for reflection, 1/eta^2 (wi.z > 0) or eta^2 (wi.z < 0) for transmission."""
        wi, wo = self._pair(wi, wo)
        return self._scale(wi, wo)

    def time_eval(self, wi, wo) -> float:
        """ns per eval of a single-threaded C++ loop over the pairs (no Python,
        no threads): the reference for the batch calls' throughput."""
        wi, wo = self._pair(wi, wo)
        return self._time_eval(wi, wo)

    def __repr__(self):
        return (f"<fourierbsdf.BSDF {self.dtype.name} {self.density} "
                f"of {self.table!r}>")


def plot_lobe(table, *args, **kwargs):
    """Draw a lobe of the table (needs matplotlib); see fourierbsdf.plot.plot_lobe."""
    from .plot import plot_lobe as _plot_lobe
    return _plot_lobe(table, *args, **kwargs)

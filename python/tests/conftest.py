"""Shared fixtures of the Python tests (fixed seeds throughout)."""

import os
import pathlib

import numpy as np
import pytest

import fourierbsdf as fb

ROOT = pathlib.Path(__file__).resolve().parents[2]


@pytest.fixture(scope="session")
def cli():
    """The fbsdf tool of the C++ build (FBSDF_CLI, else build/tools/fbsdf)."""
    path = pathlib.Path(os.environ.get("FBSDF_CLI", ROOT / "build" / "tools" / "fbsdf"))
    if not path.is_file():
        pytest.fail(f"the fbsdf tool is not built at {path} (set FBSDF_CLI or build it: "
                    f"FBSDF_TARGETS=fbsdf bash scripts/build.sh)")
    return str(path)


@pytest.fixture(scope="session")
def gold():
    return fb.make("conductor", material="Au", alpha=0.2, tolerance=1e-3)


@pytest.fixture(scope="session")
def glass():
    return fb.make("dielectric", alpha=0.3, eta=1.5)


@pytest.fixture(scope="session")
def aniso():
    return fb.make("conductor", material="Cu", alpha_u=0.15, alpha_v=0.35, tolerance=3e-3)


def directions(rng, n, dtype=np.float32, upper=None):
    """n unit vectors, uniform on the sphere (upper=True/False: one hemisphere)."""
    v = rng.normal(size=(n, 3))
    v /= np.linalg.norm(v, axis=1)[:, None]
    if upper is not None:
        v[:, 2] = np.abs(v[:, 2]) * (1 if upper else -1)
    return v.astype(dtype)

"""Pictures of a table's lobe (matplotlib): a polar slice in the plane of
incidence and images of the hemispheres of outgoing directions."""

from __future__ import annotations

import numpy as np

from . import BSDF, Table


def _incident(mu_i, phi_i):
    s = np.sqrt(max(0.0, 1.0 - mu_i * mu_i))
    return np.array([s * np.cos(phi_i), s * np.sin(phi_i), mu_i])


def _luminance(rgb):
    return 0.212671 * rgb[..., 0] + 0.715160 * rgb[..., 1] + 0.072169 * rgb[..., 2]


def lobe_slice(table: Table, mu_i: float, phi_i: float = 0.0, count: int = 721):
    """The plane of incidence: angles theta (radians from the normal, in
    [-pi, pi], positive on wi's side of the normal, as wo.x > 0 is for phi_i = 0)
    and the (count, 3) values f * |cos theta_o| of eval there."""
    b = BSDF(table, dtype="float64")
    theta = np.linspace(-np.pi, np.pi, count)
    c, s = np.cos(phi_i), np.sin(phi_i)
    wo = np.stack([np.sin(theta) * c, np.sin(theta) * s, np.cos(theta)], axis=1)
    wi = np.repeat(_incident(mu_i, phi_i)[None, :], count, axis=0)
    return theta, b.eval(wi, wo)


def hemisphere_image(table: Table, mu_i: float, phi_i: float = 0.0, size: int = 129,
                     lower: bool = False):
    """A (size, size, 3) image of eval over the hemisphere of wo seen from
    above (lower=False: wo.z > 0) or below (lower=True), in the projection
    (x, y) = (wo.x, wo.y); NaN outside the unit disk."""
    b = BSDF(table, dtype="float64")
    x = np.linspace(-1.0, 1.0, size)
    X, Y = np.meshgrid(x, -x)  # image rows from +y (top) to -y
    R2 = X * X + Y * Y
    inside = R2 < 1.0
    Z = np.sqrt(np.clip(1.0 - R2, 0.0, 1.0)) * (-1.0 if lower else 1.0)
    wo = np.stack([X[inside], Y[inside], Z[inside]], axis=1)
    wi = np.repeat(_incident(mu_i, phi_i)[None, :], len(wo), axis=0)
    img = np.full((size, size, 3), np.nan)
    img[inside] = b.eval(wi, wo)
    return img


def plot_lobe(table: Table, mu_i: float = 0.7, phi_i: float = 0.0, out=None, size: int = 129,
              title: str | None = None, log: bool = False):
    """Draw the lobe of `table` for the incident direction (mu_i = cos theta_i,
    phi_i): a polar plot of f * |cos theta_o| in the plane of incidence (R, G,
    B lines) and hemisphere images of its luminance (reflection; transmission
    too when the table has it). `out`: a file name to save the figure (PNG,
    ...). log=True draws the images on a log scale. Returns the figure."""
    import matplotlib.pyplot as plt  # headless: matplotlib picks its Agg backend
    from matplotlib.colors import LogNorm

    if not isinstance(table, Table):
        raise TypeError(f"plot_lobe: expected a fourierbsdf.Table, got {type(table).__name__}")
    if not (-1.0 <= mu_i <= 1.0) or mu_i == 0.0:
        raise ValueError(f"plot_lobe: mu_i must be in [-1, 1] and not 0, got {mu_i}")
    info = table.info()
    transmissive = info["front_transmission"] or info["back_transmission"]
    above = mu_i > 0
    # the side of wi is reflection, the other side transmission
    images = [("reflection", not above)]
    if transmissive:
        images.append(("transmission", above))
    theta, vals = lobe_slice(table, mu_i, phi_i)

    fig = plt.figure(figsize=(4.2 * (1 + len(images)), 4.4))
    ax = fig.add_subplot(1, 1 + len(images), 1, projection="polar")
    ax.set_theta_zero_location("N")
    ax.set_theta_direction(-1)
    for c, color in enumerate(("tab:red", "tab:green", "tab:blue")):
        ax.plot(theta, vals[:, c], color=color, lw=1.2, label="RGB"[c])
    ti = np.arccos(np.clip(mu_i, -1, 1))
    rmax = float(np.nanmax(vals)) if np.nanmax(vals) > 0 else 1.0
    ax.plot([ti, ti], [0, rmax], color="k", lw=1, ls="--", label="wi")
    if not transmissive and above:
        ax.set_thetalim(-np.pi / 2, np.pi / 2)
    ax.set_title(f"plane of incidence (right: +x), f |cos| (mu_i = {mu_i:g})", fontsize=9)
    ax.legend(loc="upper left", bbox_to_anchor=(-0.12, 1.02), fontsize=7)

    for k, (label, lower) in enumerate(images):
        img = hemisphere_image(table, mu_i, phi_i, size=size, lower=lower)
        lum = _luminance(img)
        a = fig.add_subplot(1, 1 + len(images), 2 + k)
        finite = lum[np.isfinite(lum) & (lum > 0)]
        norm = None
        if log and finite.size:
            norm = LogNorm(vmin=max(finite.max() * 1e-4, finite.min()), vmax=finite.max())
        im = a.imshow(np.where(np.isfinite(lum), lum, np.nan), extent=(-1, 1, -1, 1),
                      cmap="inferno", norm=norm)
        fig.colorbar(im, ax=a, fraction=0.046, pad=0.04)
        a.set_title(f"{label}: wo.z {'< 0' if lower else '> 0'} (luminance)", fontsize=9)
        a.set_xlabel("wo.x")
        a.set_ylabel("wo.y")
    name = title if title is not None else table.name
    fig.suptitle(f"{name}  (phi_i = {phi_i:g})", fontsize=10)
    fig.tight_layout()
    if out is not None:
        fig.savefig(out, dpi=100)
    return fig

"""Example: a pile of spheres settling in an open box (3D, ``bondem.spheres``).

Builds a loose lattice of polydisperse spheres above the floor of a box of five plane walls
(the front one is open in the picture: it is drawn only from behind), lets them settle
under gravity, writes a VTK series for ParaView (``vtk/frames_particles.pvd``,
``frames_contacts.pvd``, ``frames_walls.pvd``: see "Seeing a 3D run in ParaView" in
docs/guide/spheres.md) and renders the README's picture ``pile3d.png`` with matplotlib:
shaded spheres ray-cast into a depth buffer (an orthographic view, Lambert shading), so
that spheres hide one another and the back walls as they should, coloured by their number
of contacts.

Run: python examples/pile3d.py [OUT_DIR] [PICTURE]   (about 30 s warm, 800 spheres, 0.18 s;
defaults results/pile3d and docs/img/pile3d.png)
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

import bondem
from bondem.io import write_png
from bondem.spheres import PlaneWall, Simulation
from bondem.spheres.vtk import VTKSeries, plane_quad

R = 1e-3  # the largest radius [m]


def build_pile(n=(10, 10, 8), seed: int = 0) -> Simulation:
    """Spheres of radius U[0.8, 1] mm on a jittered cubic lattice (pitch 2.3 mm: no two
    overlap) in an open box of plane walls (a floor and four sides); the time step is half
    the critical one."""
    rng = np.random.default_rng(seed)
    pitch = 2.3 * R
    g = np.stack(np.meshgrid(*[np.arange(k) for k in n], indexing="ij"), -1).reshape(-1, 3)
    x = g * pitch + 1.2 * R + rng.uniform(-0.1 * R, 0.1 * R, g.shape)
    model = bondem.contact.Linear(kn=1e4, friction=0.4, damping_ratio=0.3,
                                  rolling_stiffness=2e-5, rolling_friction=0.05)
    sim = Simulation(model, gravity=(0.0, 0.0, -9.81), local_damping=0.05)
    sim.add_particles(x, radius=rng.uniform(0.8 * R, R, len(x)), density=2500.0)
    sim.dt = 0.5 * sim.critical_dt()
    side = np.array(n) * pitch + 0.4 * R
    for point, normal in (((0, 0, 0), (0, 0, 1)), ((0, 0, 0), (1, 0, 0)),
                          ((side[0], 0, 0), (-1, 0, 0)), ((0, 0, 0), (0, 1, 0)),
                          ((0, side[1], 0), (0, -1, 0))):
        sim.add_wall(PlaneWall(point, normal))
    return sim


def settle(sim: Simulation, folder: Path, steps: int = 20_000, every: int = 2_000
           ) -> VTKSeries:
    """Run ``steps`` steps, writing a VTK frame into ``folder`` before and every ``every``
    steps; returns the series."""
    series = VTKSeries(folder)
    series(sim)  # the initial state
    sim.run(steps, callback=series, every=every)
    return series


def _view(elev: float, azim: float) -> np.ndarray:
    """Rows: the screen's right, up, and toward-the-viewer unit vectors (world frame)."""
    e, a = np.radians(elev), np.radians(azim)
    toward = np.array([np.cos(e) * np.cos(a), np.cos(e) * np.sin(a), np.sin(e)])
    right = np.array([-np.sin(a), np.cos(a), 0.0])
    return np.array([right, np.cross(toward, right), toward])


def rasterize(x, radius, value, quads=(), elev: float = 25.0, azim: float = -60.0,
              pixels: int = 700, cmap: str = "viridis", vrange=None):
    """Shaded spheres (centres ``x`` [m] (n, 3), ``radius`` [m], colour by ``value``) and
    quads ((4, 3) corners [m], light grey, drawn when their front faces the viewer: the
    corners counter-clockwise seen from their front) in an orthographic view, by ray casting
    into a depth buffer. Returns (RGB image (h, w, 3), extent [m] for ``imshow``)."""
    import matplotlib

    view = _view(elev, azim)
    p = np.asarray(x, float) @ view.T  # screen (u, v) and depth (toward the viewer)
    corners = [np.asarray(q, float) @ view.T for q in quads]
    pts = np.concatenate([p[:, :2] - radius[:, None], p[:, :2] + radius[:, None],
                          *[c[:, :2] for c in corners]])
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    h = (hi - lo).max() / pixels
    w_px, h_px = (np.ceil((hi - lo) / h).astype(int) + 1)
    depth = np.full((h_px, w_px), -np.inf)
    img = np.ones((h_px, w_px, 3))
    light = np.array([-0.35, 0.55, 0.75])
    light /= np.linalg.norm(light)
    uu = lo[0] + h * (np.arange(w_px) + 0.5)
    vv = lo[1] + h * (np.arange(h_px) + 0.5)
    for c in corners:  # a plane quad: ray (u, v) meets it where its depth solves n·X = n·c0
        n = np.cross(c[1] - c[0], c[3] - c[0])
        if n[2] <= 1e-12 * np.abs(n).max():  # seen from behind: culled (the open front)
            continue
        U, V = np.meshgrid(uu, vv)
        Z = c[0, 2] - (n[0] * (U - c[0, 0]) + n[1] * (V - c[0, 1])) / n[2]
        inside = np.ones(U.shape, bool)
        for k in range(4):  # on the inner side of each edge (convex, counter-clockwise)
            a, b = c[k], c[(k + 1) % 4]
            inside &= (b[0] - a[0]) * (V - a[1]) - (b[1] - a[1]) * (U - a[0]) >= 0
        hit = inside & (Z > depth)
        depth[hit] = Z[hit]
        shade = 0.80 + 0.15 * abs(float(n @ light)) / np.linalg.norm(n)
        img[hit] = shade
    vmin, vmax = (np.min(value), np.max(value)) if vrange is None else vrange
    colours = matplotlib.colormaps[cmap](np.clip((np.asarray(value, float) - vmin)
                                                 / max(vmax - vmin, 1e-300), 0, 1))[:, :3]
    for k in np.argsort(p[:, 2]):  # far to near (the depth test decides anyway)
        r = radius[k]
        i0, i1 = np.searchsorted(uu, [p[k, 0] - r, p[k, 0] + r])
        j0, j1 = np.searchsorted(vv, [p[k, 1] - r, p[k, 1] + r])
        du = (uu[i0:i1] - p[k, 0])[None, :] / r
        dv = (vv[j0:j1] - p[k, 1])[:, None] / r
        d2 = du**2 + dv**2
        dz = np.sqrt(np.clip(1.0 - d2, 0.0, None))
        z = p[k, 2] + r * dz
        win = depth[j0:j1, i0:i1]
        hit = (d2 < 1.0) & (z > win)
        lam = np.clip(du * light[0] + dv * light[1] + dz * light[2], 0.0, None)
        spec = lam**24
        shade = (0.25 + 0.75 * lam)[..., None] * colours[k] + 0.35 * spec[..., None]
        win[hit] = z[hit]
        img[j0:j1, i0:i1][hit] = np.clip(shade[hit], 0.0, 1.0)
    return img, (lo[0], lo[0] + w_px * h, lo[1], lo[1] + h_px * h)


def render(sim: Simulation, path: Path, pixels: int = 700) -> Path:
    """The picture of ``sim``: its spheres coloured by their number of contacts, the back
    walls of the box (``plane_quad``, as in the VTK series) in grey, saved as PNG."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    p = sim.particles
    c = sim.contacts()
    z = np.bincount(c["i"], minlength=p.n) + np.bincount(c["j"], minlength=p.n)
    z += sum((wall.inside(p.x - p.radius[:, None] * wall.normal)).astype(int)
             for wall in sim.walls if isinstance(wall, PlaneWall))  # wall contacts
    quads = [plane_quad(w, p.x, p.radius) for w in sim.walls if isinstance(w, PlaneWall)]
    vmax = max(int(z.max()), 1)
    img, ext = rasterize(p.x, p.radius, z, quads, pixels=pixels, vrange=(0, vmax))
    fig, ax = plt.subplots(figsize=(5.5, 5.0))
    ax.imshow(img, origin="lower", extent=ext, interpolation="antialiased")
    ax.set_axis_off()
    sm = plt.cm.ScalarMappable(cmap="viridis", norm=plt.Normalize(0, vmax))
    fig.colorbar(sm, ax=ax, shrink=0.7, label="contacts per sphere (walls included)")
    ax.set_title(f"{p.n} spheres settled in a box, t = {sim.time:.2f} s", fontsize=10)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    write_png(path, fig, dpi=200, vector=None, bbox_inches="tight")
    return path


def main(out: Path = Path("results/pile3d"), picture: Path | None = None, n=(10, 10, 8),
         steps: int = 20_000, every: int = 2_500) -> dict:
    """Build, settle, write the series into ``out/vtk`` and the picture (default
    ``out/pile3d.png``); returns a summary."""
    out = Path(out)
    sim = build_pile(n)
    series = settle(sim, out / "vtk", steps, every)
    png = render(sim, out / "pile3d.png" if picture is None else Path(picture))
    weight = float(sim.particles.mass.sum() * 9.81)
    return {"n_particles": sim.particles.n, "time": sim.time, "frames": len(series.frames),
            "floor_over_weight": float(-sim.walls[0].force[2] / weight),
            "pvd": series.pvd(), "picture": png}


if __name__ == "__main__":
    out = Path(sys.argv[1]) if len(sys.argv) > 1 else Path("results/pile3d")
    pic = Path(sys.argv[2]) if len(sys.argv) > 2 else Path("docs/img/pile3d.png")
    s = main(out, pic)
    print(f"{s['n_particles']} spheres, t = {s['time']:.3f} s, the floor carries "
          f"{s['floor_over_weight']:.2f} of the weight; {s['frames']} frames: "
          f"{s['pvd']}; picture {s['picture']}")

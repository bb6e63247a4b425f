"""CAD export: binary STL of the body, SVG of the 2-D pattern, and print segments for a bed size."""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from spirob_fleet.atomic import write_bytes_atomic
from spirob_fleet.design import equations as eq
from spirob_fleet.design.mesh import Mesh
from spirob_fleet.design.model import SpiralDesign
from spirob_fleet.design.outline import outline_m
from spirob_fleet.errors import DesignError

_STL_DTYPE = np.dtype(
    [("normal", "<f4", (3,)), ("v0", "<f4", (3,)), ("v1", "<f4", (3,)), ("v2", "<f4", (3,)), ("attr", "<u2")]
)


def stl_bytes(mesh: Mesh, *, scale: float = 1000.0, name: str = "spirob") -> bytes:
    """Binary STL of a mesh; `scale` converts metres to the file's unit (mm by default, as slicers expect)."""
    vertices, faces = mesh
    tri = vertices[faces] * scale
    normals = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    lengths = np.linalg.norm(normals, axis=1, keepdims=True)
    normals = np.divide(normals, lengths, out=np.zeros_like(normals), where=lengths > 0)
    records = np.zeros(len(faces), dtype=_STL_DTYPE)
    records["normal"], records["v0"], records["v1"], records["v2"] = normals, tri[:, 0], tri[:, 1], tri[:, 2]
    header = f"spirob-fleet {name} (mm)".encode()[:80].ljust(80, b" ")
    return header + np.uint32(len(faces)).tobytes() + records.tobytes()


def write_stl(path: str | Path, mesh: Mesh, *, name: str = "spirob") -> Path:
    """Write a binary STL in millimetres."""
    path = Path(path)
    write_bytes_atomic(path, stl_bytes(mesh, name=name))
    return path


def read_stl(path: str | Path) -> np.ndarray:
    """Triangles (n, 3, 3) of a binary STL, in the file's unit."""
    data = Path(path).read_bytes()
    if len(data) < 84:
        raise DesignError(f"{path} is not a binary STL (only {len(data)} bytes)")
    count = int(np.frombuffer(data, "<u4", 1, 80)[0])
    if len(data) != 84 + count * _STL_DTYPE.itemsize:
        raise DesignError(f"{path}: header says {count} triangles but the size does not match")
    rec = np.frombuffer(data, _STL_DTYPE, count, 84)
    return np.stack([rec["v0"], rec["v1"], rec["v2"]], axis=1)


def _svg_path(points_mm: np.ndarray, *, closed: bool = True) -> str:
    d = " ".join(f"{'M' if i == 0 else 'L'}{x:.4f},{y:.4f}" for i, (x, y) in enumerate(points_mm))
    return d + (" Z" if closed else "")


def svg_text(design: SpiralDesign) -> str:
    """SVG (mm) of the straight 2-D pattern with unit joints and cable holes, and the spiral it came from."""
    scale = 1000.0
    outline = outline_m(design) * scale
    margin = 0.05 * design.straight_length_m * scale + 2.0
    half_w = float(np.abs(outline[:, 1]).max())
    spiral_r = float(eq.rho(design.a_m, design.b, design.theta0_rad + 2 * math.pi)) * scale
    width = design.straight_length_m * scale + 2 * margin
    pattern_h = 2 * half_w + 2 * margin
    height = pattern_h + 2 * spiral_r + 2 * margin
    parts = [
        f'<svg xmlns="http://www.w3.org/2000/svg" width="{width:.3f}mm" height="{height:.3f}mm" '
        f'viewBox="0 0 {width:.4f} {height:.4f}">',
        f"<title>SpiRob {design.name}: {design.n_units} units, b={design.b:.4f}</title>",
        f'<g transform="translate({margin:.4f},{margin + half_w:.4f}) scale(1,-1)" fill="none" '
        f'stroke="black" stroke-width="{max(half_w / 200, 0.01):.4f}">',
        f'<path id="body" d="{_svg_path(outline)}"/>',
    ]
    for unit in design.units:
        x = unit.joint_x_m * scale
        t = unit.joint_thickness_m * scale
        parts.append(f'<line class="joint" x1="{x:.4f}" y1="{-t / 2:.4f}" x2="{x:.4f}" y2="{t / 2:.4f}"/>')
        for hx, hy, _ in unit.hole_positions_m:
            r = max(0.04 * unit.width_m * scale, 0.01)
            parts.append(
                f'<circle class="hole" cx="{(unit.x_start_m + hx) * scale:.4f}" cy="{hy * scale:.4f}" '
                f'r="{r:.4f}"/>'
            )
    parts.append("</g>")
    # the construction of Figure 1B: spiral, central spiral and the rays at Δθ
    cx, cy = width / 2, pattern_h + spiral_r + margin
    theta = np.linspace(0.0, design.theta0_rad + 2 * math.pi, 600)
    spiral = np.column_stack([np.cos(theta), np.sin(theta)]) * eq.rho(design.a_m, design.b, theta)[:, None]
    thc = theta[theta <= design.theta0_rad]
    central = np.column_stack([np.cos(thc), np.sin(thc)]) * eq.rho_c(design.a_m, design.b, thc)[:, None]
    parts.append(
        f'<g transform="translate({cx:.4f},{cy:.4f}) scale(1,-1)" fill="none" stroke="gray" '
        f'stroke-width="{max(spiral_r / 300, 0.01):.4f}">'
    )
    parts.append(f'<path id="spiral" d="{_svg_path(spiral * scale, closed=False)}"/>')
    central_d = _svg_path(central * scale, closed=False)
    parts.append(f'<path id="central-spiral" stroke-dasharray="1,1" d="{central_d}"/>')
    for unit in design.units:
        t = unit.theta_start_rad
        r0 = float(eq.rho(design.a_m, design.b, t)) * scale
        r1 = float(eq.rho(design.a_m, design.b, t + 2 * math.pi)) * scale
        parts.append(
            f'<line class="ray" x1="{r0 * math.cos(t):.4f}" y1="{r0 * math.sin(t):.4f}" '
            f'x2="{r1 * math.cos(t):.4f}" y2="{r1 * math.sin(t):.4f}"/>'
        )
    parts += ["</g>", "</svg>"]
    return "\n".join(parts) + "\n"


def write_svg(path: str | Path, design: SpiralDesign) -> Path:
    """Write the 2-D pattern as SVG (mm)."""
    path = Path(path)
    write_bytes_atomic(path, svg_text(design).encode())
    return path


@dataclass(frozen=True, slots=True)
class PrintSegment:
    """A run of units printed in one piece (joined to the next by a dovetail, as in the paper)."""

    first_unit: int
    last_unit: int
    length_m: float
    width_m: float


def print_segments(design: SpiralDesign, bed_m: float) -> list[PrintSegment]:
    """Split the body, tip to base, into the fewest runs of whole units that each fit a square bed."""
    if not bed_m > 0:
        raise DesignError(f"bed size must be > 0, got {bed_m * 1000:g} mm")
    segments: list[PrintSegment] = []
    first = 0
    for i, unit in enumerate(design.units):
        if unit.width_m > bed_m or unit.length_m > bed_m:
            raise DesignError(
                f"unit {i} ({unit.length_m * 1000:.1f} × {unit.width_m * 1000:.1f} mm) does not fit a "
                f"{bed_m * 1000:g} mm bed",
                hint="use a larger printer, or scale the design down",
            )
        start = design.units[first].x_start_m
        if unit.joint_x_m - start > bed_m:
            prev = design.units[i - 1]
            segments.append(PrintSegment(first, i - 1, prev.joint_x_m - start, prev.width_m))
            first = i
    start = design.units[first].x_start_m
    last = design.units[-1]
    segments.append(PrintSegment(first, last.index, last.joint_x_m - start, last.width_m))
    return segments

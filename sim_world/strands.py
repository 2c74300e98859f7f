"""Growing explicit 3D hair strands from the scalp along the groomed flow.

Hair grows in clumps: guide strands are integrated through the flow field (flow_field.py) with
collisions against the head, then each strand follows its clump's guide from its own root,
converging towards the clump tip, the way real hair forms wisps. Curl is a wave (wavy) or helix
(curly) around the centreline, shared within a clump; teasing bends clumps and strands off the
flow, lifts them from the scalp and frizzes them. Everything is drawn from one seeded generator.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .flow_field import groomed_flow
from .head import Head
from .style import CURL_SHAPE, LAYER_M, LENGTH_M, HairStyle

STRANDS_PER_CLUMP = 12
# Strand count of a full head at density 1, per length (longer hair covers more with fewer).
_STRAND_COUNT = {"short": 9000, "medium": 7000, "long": 5200}
_SEGMENT_M = {"straight": 0.010, "wavy": 0.005, "curly": 0.0028}
_CURL_SHRINK = {"straight": 1.0, "wavy": 0.92, "curly": 0.7}  # centreline length / strand length


@dataclass
class Strands:
    """Hair as polylines in the head frame.

    points (S, P, 3) metres, vertex 0 is the root; rest_len (S, P-1) segment rest lengths (m);
    colour (S, 3) linear RGB 0..1.
    """

    points: np.ndarray
    rest_len: np.ndarray
    colour: np.ndarray


def _frames(head: Head, c: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Tangent, head-normal and binormal (each (S, P, 3)) along polylines c (S, P, 3)."""
    t = np.gradient(c, axis=1)
    t /= np.maximum(np.linalg.norm(t, axis=-1, keepdims=True), 1e-12)
    n = head.normal(c.reshape(-1, 3)).reshape(c.shape)
    b = np.cross(t, n)
    b /= np.maximum(np.linalg.norm(b, axis=-1, keepdims=True), 1e-12)
    n = np.cross(b, t)
    return t, n, b


def push_out(head: Head, p: np.ndarray, clearance_m: np.ndarray) -> np.ndarray:
    """Move (N, 3) points that are closer than clearance_m (N,) to the head out to that distance."""
    d = head.sdf(p)
    inside = d < clearance_m
    if inside.any():
        p = p.copy()
        p[inside] += (clearance_m[inside] - d[inside])[:, None] * head.normal(p[inside])
    return p


def sample_roots(head: Head, count: int, rng: np.random.Generator) -> np.ndarray:
    """(count, 3) head-frame root positions spread over the scalp above a slightly ragged hairline."""
    roots = np.empty((0, 3))
    s = head.params.scale
    while len(roots) < count:
        u = rng.normal(size=(4 * count, 3))
        u /= np.linalg.norm(u, axis=1, keepdims=True)
        p = head.project_to_surface(np.array([-0.012, 0.0, 0.018]) * s + u * np.array([0.098, 0.077, 0.1]) * s)
        keep = head.above_hairline_m(p) > rng.uniform(-0.003, 0.006, len(p)) * s
        roots = np.concatenate([roots, p[keep]])
    return roots[:count]


def _grow(
    head: Head,
    style: HairStyle,
    roots: np.ndarray,
    length: np.ndarray,
    layer: np.ndarray,
    n_vertices: int,
    rng: np.random.Generator,
) -> np.ndarray:
    """Integrate centrelines (S, P, 3) from roots through the flow, teased off it, against the head."""
    S = len(roots)
    seg = (length / (n_vertices - 1))[:, None]
    c = np.empty((S, n_vertices, 3))
    c[:, 0] = roots
    tease = style.teased
    phase, freq = rng.uniform(0, 2 * np.pi, (S, 2)), rng.uniform(12.0, 40.0, (S, 2))
    bias = rng.normal(0.0, 1.0, (S, 2))
    for k in range(1, n_vertices):
        prev = c[:, k - 1]
        n = head.normal(prev)
        v = groomed_flow(head, style, prev, n)
        b = np.cross(v, n)
        s = k * seg[:, 0]
        # Teasing: each clump wanders sideways and lifts, smoothly along its length.
        side = 0.55 * bias[:, 0] + 0.6 * np.sin(freq[:, 0] * s + phase[:, 0])
        lift = 0.25 * np.abs(bias[:, 1]) + 0.25 * np.sin(freq[:, 1] * s + phase[:, 1])
        v = v + tease * (side[:, None] * b + lift[:, None] * n)
        v /= np.linalg.norm(v, axis=1, keepdims=True)
        nxt = prev + seg * v
        # Hair lying on the head (gravity into the surface) stays at its layer height.
        lying = np.clip(-3.0 * n[:, 2], 0.0, 1.0)
        d = head.sdf(nxt)
        over = np.maximum(d - layer, 0.0) * lying * (1.0 - 0.7 * tease)
        nxt -= over[:, None] * n
        c[:, k] = push_out(head, nxt, layer)
    return c


def grow_strands(head: Head, style: HairStyle, rng: np.random.Generator) -> Strands:
    """Grow the full head of hair for `style` (deterministic for a given generator state)."""
    s = head.params.scale
    n_strands = max(STRANDS_PER_CLUMP, int(_STRAND_COUNT[style.length] * style.density))
    n_clumps = n_strands // STRANDS_PER_CLUMP
    length = LENGTH_M[style.length] * _CURL_SHRINK[style.curl] * s
    n_vertices = int(np.ceil(length / _SEGMENT_M[style.curl])) + 1
    guide_roots = sample_roots(head, n_clumps, rng)
    # Hair from higher on the head lies over hair from lower down.
    z = guide_roots[:, 2]
    rank = np.clip(0.7 * (z - z.min()) / max(np.ptp(z), 1e-9) + 0.3 * rng.uniform(size=n_clumps), 0, 1)
    layer_g = (0.002 + (LAYER_M[style.length] - 0.002) * rank) * (1.0 + 1.5 * style.teased) * s
    length_g = length * rng.uniform(0.8, 1.1, n_clumps)
    guides = _grow(head, style, guide_roots, length_g, layer_g, n_vertices, rng)

    # Strands: own root near the guide root, converging to the guide towards the tip.
    clump = np.repeat(np.arange(n_clumps), STRANDS_PER_CLUMP)
    _, gn, gb = _frames(head, guides)
    spread = rng.normal(0.0, 0.005 * s, (len(clump), 2))
    u = np.linspace(0.0, 1.0, n_vertices)[None, :, None]
    converge = 1.0 - 0.45 * u
    pts = guides[clump] + converge * (spread[:, 0, None, None] * gb[clump] + 0.3 * spread[:, 1, None, None] * gn[clump])
    frizz = rng.normal(0.0, 1.0, pts.shape) * (0.0004 + 0.002 * style.teased) * s * u
    pts += frizz
    pts = _add_curl(style, pts, gn[clump], gb[clump], clump, rng)
    layer = layer_g[clump] + np.abs(spread[:, 1]) * 0.3
    pts[:, 0] = guides[clump, 0] + spread[:, 0, None] * gb[clump, 0]
    pts[:, 0] = head.project_to_surface(pts[:, 0], 2)
    pts[:, 1:] = push_out(head, pts[:, 1:].reshape(-1, 3), np.repeat(layer * 0.6, n_vertices - 1)).reshape(
        len(clump), n_vertices - 1, 3
    )
    rest = np.linalg.norm(np.diff(pts, axis=1), axis=-1)
    return Strands(points=pts, rest_len=rest, colour=strand_colours(style, clump, rng))


def _add_curl(
    style: HairStyle, pts: np.ndarray, n: np.ndarray, b: np.ndarray, clump: np.ndarray, rng: np.random.Generator
) -> np.ndarray:
    """Wave (in the hair surface) or helix (around the centreline), phase and period per clump.

    n, b (S, P, 3): the clump guide's normal and binormal frames along each strand."""
    wavelength, amplitude = CURL_SHAPE[style.curl]
    if amplitude == 0.0:
        return pts
    n_clumps = clump.max() + 1
    arc = np.concatenate([np.zeros((len(pts), 1)), np.cumsum(np.linalg.norm(np.diff(pts, axis=1), axis=-1), 1)], 1)
    lam = (wavelength * rng.uniform(0.8, 1.25, n_clumps))[clump][:, None]
    amp = (amplitude * rng.uniform(0.7, 1.3, n_clumps))[clump][:, None]
    phi = rng.uniform(0, 2 * np.pi, n_clumps)[clump][:, None]
    ramp = np.clip(arc / 0.025, 0.0, 1.0) * amp
    theta = 2 * np.pi * arc / lam + phi
    if style.curl == "wavy":
        off = (ramp * np.sin(theta))[..., None] * b + (0.25 * ramp * np.cos(theta))[..., None] * n
    else:
        off = (ramp * np.cos(theta))[..., None] * b + (ramp * (0.6 + np.sin(theta)))[..., None] * n
    return pts + off


# Base hair colours, linear RGB (melanin-rich black to grey).
HAIR_RGB = {
    "black": (0.018, 0.015, 0.013),
    "brown": (0.10, 0.055, 0.028),
    "auburn": (0.24, 0.075, 0.030),
    "blond": (0.58, 0.42, 0.22),
    "grey": (0.42, 0.41, 0.40),
    "blue-black": (0.012, 0.014, 0.030),  # untrained: no dataset samples it
}


def strand_colours(style: HairStyle, clump: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """Per-strand linear RGB: the style's colour with per-clump and per-strand variation."""
    base = np.asarray(HAIR_RGB[style.color])
    n_clumps = clump.max() + 1
    gain = np.exp(rng.normal(0.0, 0.18, n_clumps)[clump] + rng.normal(0.0, 0.12, len(clump)))
    hue = 1.0 + rng.normal(0.0, 0.05, (len(clump), 3))
    colour = base * gain[:, None] * hue
    if style.color == "grey":  # grey hair is a mix of white and still-pigmented strands
        dark = rng.uniform(size=len(clump)) < 0.35
        colour[dark] = np.array([0.09, 0.07, 0.055]) * gain[dark, None]
        colour[~dark] *= 1.5
    return np.clip(colour, 0.005, 0.95)

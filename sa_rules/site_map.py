"""Nav2 ``map_server`` maps: read the YAML and its image, classify the cells, and answer
"how far is the nearest obstacle?" in O(1) per query.

A site map is the pair of files a ROS 2 user already has: ``map.yaml`` (``image``,
``resolution``, ``origin``, ``negate``, ``occupied_thresh``, ``free_thresh``, optional ``mode``)
and the PGM/PNG (or BMP) image it names, absolute or relative to the YAML's folder, as
map_server resolves it. :func:`load_map` turns them into an :class:`OccupancyMap`.

Cell values: map_server's, bit for bit
    The classification follows ``nav2_map_server/src/map_io.cpp`` ``loadMapFromFile`` of Nav2's
    ``humble`` branch (ros-navigation/navigation2, the per-pixel loop; read at commit
    3c3db59d6), which is also what the ROS 1 map_server and the Nav2 documentation describe.
    Per pixel, with 8-bit channels x in 0..255 (ImageMagick Q16, x·257 quanta of 65535):

    * the channels averaged are R, G, B (a grayscale pixel is R = G = B = L), plus the alpha
      (255 = opaque) in *trinary* mode when the image has an alpha channel ("to preserve
      existing behavior"): ``shade = mean(channels) / 255``;
    * ``occ = shade`` when ``negate`` else ``1 − shade`` (the doc's ``p = (255 − x) / 255``);
    * ``trinary``: 100 (occupied) if ``occ > occupied_thresh``, else 0 (free) if
      ``occ < free_thresh``, else −1 (unknown);
    * ``scale``: −1 if the pixel is not fully opaque, else 100 / 0 as in trinary, else
      ``rint((occ − free_thresh) / (occupied_thresh − free_thresh) · 100)`` (rounded half to
      even, like ``std::rint``); the shade is of R, G, B only;
    * ``raw``: ``round(shade · 255)`` (R, G, B only, ``negate`` ignored) if it is in 0..100,
      else −1.

    The ``occupancy`` array holds these values with rows from the bottom, so
    ``occupancy.ravel()`` is exactly a ``nav_msgs/OccupancyGrid``'s ``data``. Nav2's Jazzy and
    later branches rewrote the loop with Eigen (commit 8d6948330, "faster map loading"): they
    convert colour to ImageMagick's luminance instead of averaging, compare with ``>=``/``<=``
    and mark any non-opaque pixel unknown in trinary mode too. Both agree on every opaque
    grayscale pixel whenever no threshold is exactly k/255 — the defaults 0.65 and 0.196 are
    not — which is every map ``map_saver`` writes; they differ on colour or alpha images and
    on a pixel exactly at a threshold. Humble's is the documented behaviour, so it is the one
    kept here.

What the safety filter avoids: every cell that is not free
    ``occupied`` is ``occupancy != 0``: occupied cells, unknown ones (a robot should not drive
    where the map does not know the floor), and scale/raw's in-between values 1..99 (a cell the
    map calls partly occupied is not declared free). Everything outside the map is not free
    either: the map's edge is a wall. Nav2's costmap is laxer with its defaults (unknown space
    and in-between values drive through); a safety filter's job is to be the conservative one.

Origin yaw: refused
    map_server stores the yaw in the OccupancyGrid's origin, but Nav2's costmap (the static
    layer) reads only the origin's x and y, so a map with a non-zero yaw lands axis-aligned on
    the robot. Rotating it here would put obstacles where the robot's own stack does not, and
    ignoring it silently would hide that the file says something else; a yaw other than 0 (to
    within 1e-6 rad) is an error.

Distance field: an exact Euclidean distance transform, once, at load
    The per-tick cost must not grow with the map, so :func:`load_map` computes, for every cell
    centre, the squared distance (in cells², an exact integer) to the centre of the nearest
    not-free cell, counting a one-cell ring outside the map as not free. The transform is
    Felzenszwalb & Huttenlocher's (2012) separable one in pure numpy — scipy is not a
    dependency, and the pure version meets the load budget (``benchmarks/bench_site_map.py``):
    the 1-D distance along each row is two running extrema (``np.maximum.accumulate``), fully
    vectorised; the pass along columns builds the lower envelope of parabolas for all columns
    at once, one Python step per row (it runs along the shorter axis), with the parabolas'
    intersections compared as exact integer fractions, so the field is exact, not approximate.

Clearance: a lower bound, O(1)
    :meth:`OccupancyMap.clearance_m` bounds from below the distance from a point p to the
    nearest not-free cell *square* (the closed cell, not its centre). With c the centre of the
    cell containing p, D the field's distance at c, h half a cell's diagonal and b any not-free
    cell's centre: every point of b's square is within h of b, so the distance from p to it is
    at least ``|p − b| − h ≥ |c − b| − |p − c| − h ≥ D − |p − c| − h``; the bound is
    ``max(0, D − |p − c| − h)`` (and 0 in a not-free cell or outside the map). It is short of
    the true distance T by at most ``3h − 1/2 ≈ 1.62`` cells (``h − 1/2 ≈ 0.21`` at a cell
    centre): the nearest not-free square lies within ``D + |p − c| − 1/2`` of p.

Size cap: checked before decoding
    An image's size is read from its header (Pillow's ``Image.open`` decodes nothing), and one
    of more than :data:`MAX_CELLS` cells is refused in one line before any pixel is decoded, so
    a 20,000 × 20,000 image costs a header read, not 400 MB. Pillow's own decompression-bomb
    check (which fires at ``open``, above 179 M pixels) becomes the same one line.
"""

from __future__ import annotations

import hashlib
import math
import re
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Final

import numpy as np
import numpy.typing as npt
from PIL import Image

from sa_rules.errors import SaRulesError, did_you_mean
from sa_rules.geometry import Rect
from sa_rules.loading import Located, read_yaml

MAX_CELLS: Final = 16_000_000
"""The most cells a map image may have: 4,000 × 4,000 cells is 200 m × 200 m at 5 cm. Measured
(2 cores, 2026-12-18): a 1,000 × 1,000 warehouse loads in 0.14 s, one of 4,000 × 4,000 in
2.9 s at a peak of 550 MB resident, so the cap bounds a load to seconds and well under a GB;
a larger site can be saved at a coarser resolution."""

IMAGE_FORMATS: Final = ("PNG", "PPM", "BMP")
"""What Pillow may open: the formats ``map_saver`` writes (PGM is Pillow's PPM plugin). Only
these, so that a map never hands a file to a plugin that runs an external program (EPS)."""

MODES: Final = ("trinary", "scale", "raw")
FREE: Final = 0
OCCUPIED: Final = 100
UNKNOWN: Final = -1
YAW_TOLERANCE_RAD: Final = 1e-6
REQUIRED: Final = ("image", "resolution", "origin", "negate", "occupied_thresh", "free_thresh")
KNOWN: Final = (*REQUIRED, "mode")

_HALF_DIAGONAL: Final = math.sqrt(0.5) * (1.0 + 1e-12)
"""Half a cell's diagonal, in cells, rounded up a hair so that float rounding in a query can
only make the clearance smaller."""

_BLOCK_CELLS: Final = 2_000_000
"""How many cells one lower-envelope pass works on (its state is ~10 int64 arrays of it)."""

_Q16: Final = 65535.0
"""ImageMagick's quantum range in the Q16 build map_server links against (Ubuntu's)."""


@dataclass(frozen=True, eq=False)
class OccupancyMap:
    """A loaded map: cell values, what is not free, and the distance field.

    Arrays are indexed ``[j, i]``: column i from the left (x), row j from the *bottom* (y), the
    OccupancyGrid's layout (the image's row 0 is its top, so image row r is cell row
    ``height − 1 − r``). Cell (i, j) covers ``[x0 + i·res, x0 + (i+1)·res) × [y0 + j·res,
    y0 + (j+1)·res)`` with ``(x0, y0) = origin_m``, the lower-left corner of the lower-left
    cell, as in Nav2. The arrays are read-only.
    """

    file: str
    """The map's YAML, as given."""
    image_file: str
    """The image, resolved as map_server does."""
    sha256: str
    """Of the YAML's text and the image's bytes: results can name the exact map."""
    resolution_m: float
    """Cell side, metres."""
    origin_m: tuple[float, float]
    width: int
    """Cells along x."""
    height: int
    """Cells along y."""
    mode: str
    negate: bool
    occupied_thresh: float
    free_thresh: float
    occupancy: npt.NDArray[np.int8]
    """map_server's values: 0 free, 100 occupied, −1 unknown, 1..99 (scale, raw) in between."""
    occupied: npt.NDArray[np.bool_]
    """Not free (``occupancy != 0``): what the filter avoids (module docstring)."""
    squared_distance_cells: npt.NDArray[np.int32]
    """Per cell centre: squared distance, in cells², to the nearest not-free cell's centre
    (the ring outside the map counts), exact; 0 on a not-free cell."""
    _cover: list[tuple[Rect, ...]] = field(default_factory=list, repr=False)
    """:meth:`rectangles`, once computed."""

    @property
    def bounds(self) -> Rect:
        """The map's extent, metres."""
        x0, y0 = self.origin_m
        r = self.resolution_m
        return Rect(x0, y0, x0 + self.width * r, y0 + self.height * r)

    @classmethod
    def from_grid(
        cls,
        occupancy: npt.ArrayLike,
        *,
        resolution_m: float,
        origin_m: tuple[float, float] = (0.0, 0.0),
        file: str = "<grid>",
        image_file: str = "",
        sha256: str = "",
        mode: str = "trinary",
        negate: bool = False,
        occupied_thresh: float = 0.65,
        free_thresh: float = 0.196,
    ) -> OccupancyMap:
        """A map from OccupancyGrid values (rows from the bottom; 0 is free, anything else is
        not), with its distance field: what :func:`load_map` builds, and what a generated site
        (a family's shelves as cells) can build without writing an image. A sha256 of the
        values is computed when none is given."""
        grid = np.array(occupancy, dtype=np.int8, copy=True)
        if grid.ndim != 2 or grid.size == 0:
            raise ValueError(f"occupancy must be a non-empty 2-D array (got shape {grid.shape})")
        if not resolution_m > 0.0:
            raise ValueError(f"resolution_m must be > 0 (got {resolution_m})")
        occupied = grid != FREE
        padded = np.pad(occupied, 1, constant_values=True)  # outside the map is not free
        wide = squared_distance_to_blocked(padded)[1:-1, 1:-1]
        if wide.max() >= 2**31:  # no cell is farther than half the shorter side from the ring
            raise ValueError(f"occupancy of shape {grid.shape} is too large")
        d2 = wide.astype(np.int32)  # a fresh contiguous copy, half the memory
        del wide
        for a in (grid, occupied, d2):
            a.flags.writeable = False
        height, width = grid.shape
        return cls(
            file=file,
            image_file=image_file,
            sha256=sha256 or hashlib.sha256(grid.tobytes() + str(grid.shape).encode()).hexdigest(),
            resolution_m=float(resolution_m),
            origin_m=(float(origin_m[0]), float(origin_m[1])),
            width=width,
            height=height,
            mode=mode,
            negate=negate,
            occupied_thresh=occupied_thresh,
            free_thresh=free_thresh,
            occupancy=grid,
            occupied=occupied,
            squared_distance_cells=d2,
        )

    def rectangles(self) -> tuple[Rect, ...]:
        """The not-free cells as a few axis-aligned rectangles that cover exactly them: runs
        of not-free cells along each row, a run merged with the one of the same columns in the
        row below. What the engine treats as obstacle boxes, so that a tick costs what the
        map's shapes cost, not its cells: a map drawn as k boxes gives about k rectangles,
        while a scanned map with speckle gives one per speck (see docs/sites.md). Computed
        once per map."""
        if not self._cover:
            self._cover.append(cover_rectangles(self.occupied, self.origin_m, self.resolution_m))
        return self._cover[0]

    def cell_of(self, x: float, y: float) -> tuple[int, int] | None:
        """``(i, j)`` of the cell containing the point, or None outside the map (or NaN)."""
        fx = (x - self.origin_m[0]) / self.resolution_m
        fy = (y - self.origin_m[1]) / self.resolution_m
        if 0.0 <= fx < self.width and 0.0 <= fy < self.height:
            return int(fx), int(fy)
        return None

    def occupied_at(self, x: float, y: float) -> bool:
        """Whether the point lies in a not-free cell; True outside the map."""
        cell = self.cell_of(x, y)
        return cell is None or bool(self.occupied[cell[1], cell[0]])

    def clearance_m(self, x: float, y: float) -> float:
        """A lower bound on the distance (m) from the point to the nearest not-free cell square
        (outside the map counts): ``max(0, D − |p − c| − h)``, module docstring. 0 in a
        not-free cell or outside the map. O(1): one array read, one square root."""
        r = self.resolution_m
        fx = (x - self.origin_m[0]) / r
        fy = (y - self.origin_m[1]) / r
        if not (0.0 <= fx < self.width and 0.0 <= fy < self.height):
            return 0.0
        i, j = int(fx), int(fy)
        d2 = self.squared_distance_cells.item(j, i)
        if d2 == 0:
            return 0.0
        c = math.sqrt(d2) - math.hypot(fx - i - 0.5, fy - j - 0.5) - _HALF_DIAGONAL
        return c * r if c > 0.0 else 0.0

    def distance_field_m(self) -> npt.NDArray[np.float64]:
        """Per cell centre, the distance (m) to the nearest not-free cell's centre (a new
        array, for pictures and tests; queries use :meth:`clearance_m`)."""
        out: npt.NDArray[np.float64] = np.sqrt(self.squared_distance_cells) * self.resolution_m
        return out

    def cell_centres_m(self) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
        """The x of every column's centre and the y of every row's centre, metres."""
        x0, y0 = self.origin_m
        r = self.resolution_m
        xs = x0 + (np.arange(self.width, dtype=np.float64) + 0.5) * r
        ys = y0 + (np.arange(self.height, dtype=np.float64) + 0.5) * r
        return xs.astype(np.float64), ys.astype(np.float64)


def cover_rectangles(
    occupied: npt.NDArray[np.bool_], origin_m: tuple[float, float], resolution_m: float
) -> tuple[Rect, ...]:
    """Rectangles (metres) covering exactly the True cells of ``occupied`` (rows from the
    bottom): each row's runs, merged upward while the run above spans the same columns.
    Ordered by their lower-left cell (row, then column)."""
    height, width = occupied.shape
    x0, y0 = origin_m
    r = resolution_m
    open_: dict[tuple[int, int], int] = {}  # (i0, i1) → the row the rectangle starts on
    done: list[tuple[int, int, int, int]] = []  # (j0, i0, i1, j1)
    edges = np.zeros(width + 2, dtype=np.int8)
    for j in range(height + 1):
        runs: set[tuple[int, int]] = set()
        if j < height:
            row = occupied[j]
            if row.any():
                edges[1:-1] = row
                d = np.flatnonzero(np.diff(edges))
                runs = set(zip(d[0::2].tolist(), d[1::2].tolist(), strict=True))
        for run in [k for k in open_ if k not in runs]:
            done.append((open_.pop(run), run[0], run[1], j))
        for run in runs:
            open_.setdefault(run, j)
    done.sort()
    return tuple(
        Rect(x0 + i0 * r, y0 + j0 * r, x0 + i1 * r, y0 + j1 * r) for j0, i0, i1, j1 in done
    )


# --- loading ------------------------------------------------------------------------------------


def load_map(path: str | Path) -> OccupancyMap:
    """Read a Nav2 map YAML and its image; every problem is a one-line :class:`SaRulesError`
    naming the file, the line and the field."""
    doc = read_yaml(path)
    params = _parameters(doc)
    image_path = _image_path(Path(path), params["image"])
    pixels, quantum, has_alpha, digest = _read_image(image_path, doc)
    occupancy = classify(
        pixels,
        has_alpha,
        quantum=quantum,
        mode=params["mode"],
        negate=params["negate"],
        occupied_thresh=params["occupied_thresh"],
        free_thresh=params["free_thresh"],
    )
    return OccupancyMap.from_grid(
        occupancy,
        resolution_m=params["resolution"],
        origin_m=params["origin"],
        file=doc.file,
        image_file=str(image_path),
        sha256=hashlib.sha256(doc.sha256.encode() + digest.encode()).hexdigest(),
        mode=params["mode"],
        negate=params["negate"],
        occupied_thresh=params["occupied_thresh"],
        free_thresh=params["free_thresh"],
    )


def _number(doc: Located, key: str) -> float:
    value = doc.data[key]
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise doc.error((key,), f"must be a number (got {value!r})")
    return float(value)


def _parameters(doc: Located) -> dict[str, Any]:
    """The YAML's values, checked. Unknown keys are ignored, as map_server ignores them (maps
    in the wild carry extra keys), but one that looks like a misspelt missing key is named."""
    data = doc.data
    if not isinstance(data, dict):
        raise SaRulesError(
            f"expected a YAML mapping of map parameters (got {type(data).__name__})",
            file=doc.file,
            line=1,
        )
    unknown = [str(k) for k in data if k not in KNOWN]
    for key in REQUIRED:
        if key not in data:
            close = [u for u in unknown if did_you_mean(u, [key])]
            hint = f" ('{close[0]}' is a misspelling?)" if close else ""
            raise SaRulesError(f"required field is missing{hint}", file=doc.file, line=1, field=key)
    out: dict[str, Any] = {}
    image = data["image"]
    if not isinstance(image, str) or not image.strip():
        raise doc.error(("image",), f"must be the image's file name (got {image!r})")
    out["image"] = image
    resolution = _number(doc, "resolution")
    if resolution <= 0.0:
        raise doc.error(("resolution",), f"must be > 0 metres per cell (got {resolution:g})")
    out["resolution"] = resolution
    origin = data["origin"]
    if (
        not isinstance(origin, list)
        or len(origin) != 3
        or any(isinstance(v, bool) or not isinstance(v, int | float) for v in origin)
    ):
        raise doc.error(("origin",), f"must be [x, y, yaw], three numbers (got {origin!r})")
    if abs(origin[2]) > YAW_TOLERANCE_RAD:
        raise doc.error(
            ("origin",),
            f"yaw must be 0 (got {origin[2]:g} rad): Nav2's costmap ignores a map's yaw, so a "
            "rotated map is not where the robot's stack puts it; rotate the image instead",
        )
    out["origin"] = (float(origin[0]), float(origin[1]))
    for key in ("occupied_thresh", "free_thresh"):
        value = _number(doc, key)
        if not 0.0 <= value <= 1.0:
            raise doc.error((key,), f"must be in [0, 1] (got {value:g})")
        out[key] = value
    if out["free_thresh"] >= out["occupied_thresh"]:
        raise doc.error(
            ("free_thresh",),
            f"must be less than occupied_thresh ({out['free_thresh']:g} >= "
            f"{out['occupied_thresh']:g})",
        )
    negate = data["negate"]
    if negate not in (0, 1) or not isinstance(negate, int):  # bool is an int: True, False pass
        raise doc.error(("negate",), f"must be 0 or 1 (got {negate!r})")
    out["negate"] = bool(negate)
    mode = data.get("mode", "trinary")
    if not isinstance(mode, str) or mode.lower() not in MODES:
        hint = did_you_mean(str(mode).lower(), MODES)
        raise doc.error(("mode",), f"must be one of {', '.join(MODES)} (got {mode!r}){hint}")
    out["mode"] = mode.lower()  # map_server lowercases it
    return out


def _image_path(yaml_path: Path, image: str) -> Path:
    """Absolute as given, else relative to the YAML's folder (map_server's ``dirname``)."""
    p = Path(image)
    return p if p.is_absolute() else yaml_path.parent / p


_BOMB = re.compile(r"\((\d+) pixels\)")


def _read_image(path: Path, doc: Located) -> tuple[npt.NDArray[Any], float, bool, str]:
    """Decode the image into per-pixel channel values scaled to 0..65535 (the Q16 quanta
    map_server's ImageMagick sees), shape (height, width, channels), rows flipped to the
    OccupancyGrid's bottom-first order; whether the last channel is an alpha; the file's
    sha256. The size is checked before any pixel is decoded."""

    def fail(message: str) -> SaRulesError:
        return doc.error(("image",), f"{message} (image file {str(path)!r})")

    if not path.exists():
        return _raise(fail("image file not found"))
    if path.is_dir():
        return _raise(fail("is a directory, not an image"))
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", Image.DecompressionBombWarning)
            with Image.open(path, formats=IMAGE_FORMATS) as im:
                width, height = im.size
                if width * height > MAX_CELLS:
                    raise fail(_too_large(width * height, f"{width} x {height}"))
                if width == 0 or height == 0:
                    raise fail(f"image has no cells ({width} x {height})")
                im.load()
                pixels, quantum, has_alpha = _channels(im, fail)
    except Image.DecompressionBombError as exc:
        found = _BOMB.search(str(exc))
        raise fail(_too_large(int(found.group(1)) if found else None, "")) from None
    except Image.UnidentifiedImageError:
        raise fail("cannot read the image: not a PGM, PNG or BMP file Pillow can decode") from None
    except (OSError, ValueError, SyntaxError, EOFError, MemoryError) as exc:
        raise fail(f"cannot decode the image ({exc})") from None
    digest = hashlib.sha256()
    with path.open("rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            digest.update(block)
    return pixels, quantum, has_alpha, digest.hexdigest()


def _raise(exc: SaRulesError) -> Any:
    raise exc


def _too_large(cells: int | None, dims: str) -> str:
    size = f"{dims} = {cells:,} cells" if dims and cells else f"{cells:,} cells" if cells else "?"
    return (
        f"image is too large ({size}; at most {MAX_CELLS:,} allowed): save the map at a "
        "coarser resolution"
    )


def _channels(im: Image.Image, fail: Any) -> tuple[npt.NDArray[Any], float, bool]:
    """Pillow's pixels (h, w, c) as integers, bottom row first; the ImageMagick quanta per
    unit (257 for 8-bit values, 1 for 16-bit ones); whether the last channel is an alpha."""
    mode = im.mode
    if mode in ("I", "I;16", "I;16B", "I;16L", "I;16N"):  # 16-bit PGM / PNG grayscale
        wide = np.clip(np.asarray(im), 0, 65535).astype(np.uint16)
        return wide[::-1, :, None], 1.0, False
    else:
        if mode == "1":
            im = im.convert("L")
        elif mode in ("P", "PA"):
            im = im.convert("RGBA" if mode == "PA" or "transparency" in im.info else "RGB")
        elif mode not in ("L", "LA", "RGB", "RGBA"):
            raise fail(f"image mode {mode!r} is not supported (8- or 16-bit gray, RGB or RGBA)")
        a = np.asarray(im)
        if a.ndim == 2:
            a = a[:, :, None]
        return a[::-1], 257.0, im.mode in ("LA", "RGBA")


def classify(
    pixels: npt.NDArray[Any],
    has_alpha: bool,
    *,
    quantum: float = 257.0,
    mode: str,
    negate: bool,
    occupied_thresh: float,
    free_thresh: float,
) -> npt.NDArray[np.int8]:
    """map_server's cell values (module docstring) from integer ``pixels`` (h, w, c): c is 1
    (gray), 3 (RGB), or one more with ``has_alpha``; ``quantum`` ImageMagick quanta (of
    65535) per unit: 257 for 8-bit values, 1 for 16-bit ones. Works in one float64 plane at a
    time, never a float copy of every channel."""
    colour = pixels[:, :, :-1] if has_alpha else pixels
    gray_weight = 3.0 if colour.shape[2] == 1 else 1.0  # a gray pixel averages R = G = B = L
    total = colour.sum(axis=2, dtype=np.float64)
    total *= gray_weight * quantum
    n = 3
    if mode == "trinary" and has_alpha:
        total += pixels[:, :, -1] * quantum  # humble adds alpha as a fourth channel (255 = opaque)
        n = 4
    total /= n
    shade = total
    shade /= _Q16
    out = np.full(shade.shape, UNKNOWN, dtype=np.int8)
    if mode == "raw":
        value = np.floor(shade * 255.0 + 0.5)  # std::round of a non-negative value
        ok = (value >= FREE) & (value <= OCCUPIED)
        out[ok] = value[ok].astype(np.int8)
        return out
    occ = shade if negate else 1.0 - shade
    occupied = occupied_thresh < occ
    free = ~occupied & (occ < free_thresh)
    out[occupied] = OCCUPIED
    out[free] = FREE
    if mode == "scale":
        between = ~occupied & ~free
        scaled = np.rint((occ - free_thresh) / (occupied_thresh - free_thresh) * 100.0)
        out[between] = scaled[between].astype(np.int8)
        if has_alpha:
            out[pixels[:, :, -1] * quantum != _Q16] = UNKNOWN
    return out


# --- the distance transform ----------------------------------------------------------------------


def squared_distance_to_blocked(blocked: npt.NDArray[np.bool_]) -> npt.NDArray[np.int64]:
    """Exact squared Euclidean distance, in cells², from every cell centre to the nearest True
    cell's centre (0 on a True cell). Where there is no True cell at all, every value is at
    least ``(h + w)²``. Felzenszwalb & Huttenlocher's separable transform (module docstring):
    rows first, fully vectorised, then the lower envelope along the shorter axis."""
    if blocked.shape[0] > blocked.shape[1]:
        return np.ascontiguousarray(squared_distance_to_blocked(blocked.T).T)
    h, w = blocked.shape
    big = h + w  # more than any real distance, in cells
    idx = np.arange(w, dtype=np.int32)  # int32: a row's distances fit, and half the memory
    left = np.maximum.accumulate(np.where(blocked, idx, np.int32(-big)), axis=1)
    g = idx - left
    del left
    right = np.where(blocked, idx, np.int32(w - 1 + big))[:, ::-1]
    np.minimum.accumulate(right, axis=1, out=right)
    np.minimum(g, right[:, ::-1] - idx, out=g)
    del right
    np.minimum(g, big, out=g)
    out = np.empty((h, w), dtype=np.int64)
    block = max(256, _BLOCK_CELLS // max(h, 1))  # columns per envelope pass: bounds its memory
    for c0 in range(0, w, block):
        f = g[:, c0 : c0 + block].astype(np.int64)
        out[:, c0 : c0 + block] = _lower_envelope(f * f)
    return out


def _lower_envelope(f: npt.NDArray[np.int64]) -> npt.NDArray[np.int64]:
    """``d[q, c] = min_k f[k, c] + (q − k)²`` for every column c at once: the 1-D transform of
    Felzenszwalb & Huttenlocher, its stack of parabolas kept per column. The boundary between
    two parabolas is the fraction ``num / den`` (den > 0), compared by cross-multiplying, so
    no rounding can pick a wrong parabola (products stay below 2⁶³ under :data:`MAX_CELLS`)."""
    n, m = f.shape
    cols = np.arange(m, dtype=np.int64)
    fq = (f + (np.arange(n, dtype=np.int64) ** 2)[:, None]).ravel()  # f[q] + q², flat [q*m + c]
    f_flat = f.ravel()
    v = np.zeros(n * m, dtype=np.int64)  # v[k*m + c]: vertex of column c's k-th parabola
    zn = np.zeros((n + 1) * m, dtype=np.int64)  # z[k] = zn / zd: where parabola k starts
    zd = np.ones((n + 1) * m, dtype=np.int64)
    k = np.zeros(m, dtype=np.int64)
    # the top of every column's stack, kept apart so that the common step (nothing to pop)
    # reads no scattered memory: its vertex, f + vertex², and where it starts
    top_v = np.zeros(m, dtype=np.int64)
    top_fq = fq[:m].copy()
    top_zn = np.zeros(m, dtype=np.int64)
    top_zd = np.ones(m, dtype=np.int64)
    for q in range(1, n):
        a = fq[q * m : (q + 1) * m]
        num = a - top_fq
        den = 2 * (q - top_v)
        pop = (k > 0) & (num * top_zd <= top_zn * den)
        if pop.any():
            c = np.flatnonzero(pop)
            while c.size:
                k[c] -= 1
                at = k[c] * m + c
                top_v[c] = v[at]
                top_fq[c] = fq[top_v[c] * m + c]
                top_zn[c] = zn[at]
                top_zd[c] = zd[at]
                num[c] = a[c] - top_fq[c]
                den[c] = 2 * (q - top_v[c])
                c = c[(k[c] > 0) & (num[c] * top_zd[c] <= top_zn[c] * den[c])]
        k += 1
        at = k * m + cols
        v[at] = q
        zn[at] = num
        zd[at] = den
        top_v[:] = q
        top_fq = a.copy()
        top_zn = num
        top_zd = den
    # Parabola k ≥ 1 of a column serves the rows q > z[k], up to the next one's start: its
    # first row is floor(z[k]) + 1 (exact integer floor), so counting the starts at or before
    # each row gives the parabola serving it, all columns at once.
    ks = np.arange(1, n, dtype=np.int64)[:, None]
    at = (ks * m + cols).ravel()
    start = np.maximum(zn[at] // zd[at] + 1, 0)
    live = ((ks <= k).ravel()) & (start < n)
    starts = np.bincount((start * m + np.tile(cols, n - 1))[live], minlength=n * m)
    serving = np.cumsum(starts.reshape(n, m), axis=0)
    vk = v[(serving * m + cols).ravel()].reshape(n, m)
    rows = np.arange(n, dtype=np.int64)[:, None]
    out: npt.NDArray[np.int64] = (rows - vk) ** 2 + f_flat[(vk * m + cols).ravel()].reshape(n, m)
    return out

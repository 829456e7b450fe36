"""Where the robot and the plots go on screen: a grid in the free part of the canvas.

Pure geometry (no viser). A *view* shows some items: the robot and zero or more boards
(square 2D plots). The items are laid out in a grid of equal cells inside the free area of
the canvas (on a phone, above the collapsed control sheet), each board with pixel margins for
its title, axis names, ticks and key. The camera is then chosen so that the robot's centre
falls on its cell's centre, and every board is placed in the plane through that point that is
perpendicular to the viewing direction: a plane parallel to the image plane projects without
perspective distortion, so the boards are seen face-on whatever the camera's direction
(the 3D robots keep their oblique view).

Pixel units are CSS pixels of the canvas; +y of a pixel goes down, +v of a board goes up.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

#: pixel margins around a board's square for its furniture (title + y name above, y ticks left,
#: x ticks + x name below); the key adds ``KEY_ROW_PX`` per row below
MARGIN_LEFT_PX = 52.0
MARGIN_RIGHT_PX = 14.0
MARGIN_TOP_PX = 50.0
MARGIN_BOTTOM_PX = 44.0
KEY_ROW_PX = 19.0
#: a plot at least this wide (px) has its key in two columns
KEY_TWO_COLUMNS_PX = 300.0
#: the robot fills this fraction of its cell
ROBOT_FILL = 0.92
#: the control sheet at the bottom of a phone screen (viser's mobile bottom sheet: its handle,
#: the status line and the collapsed controls row)
PHONE_SHEET_PX = 170.0
#: below this canvas width (CSS px) viser shows the mobile bottom sheet (Mantine's xs, 36 em)
MOBILE_MAX_PX = 576.0


@dataclasses.dataclass(frozen=True)
class Viewport:
    """The canvas in CSS pixels and the strip at its bottom that the control sheet covers."""

    width: float
    height: float
    covered_bottom: float = 0.0

    @property
    def portrait(self) -> bool:
        return self.width < self.height

    @classmethod
    def from_canvas(cls, image_width: int, image_height: int, dpr: float | None = None) -> Viewport:
        """The viewport from the size the client reports (device pixels of its canvas) and
        ``dpr``, device pixels per CSS pixel (:func:`guess_dpr` when not known). Below
        ``MOBILE_MAX_PX`` the control sheet overlays the canvas's bottom (on a desktop the
        docked panel sits beside the canvas)."""
        dpr = guess_dpr(image_width, image_height) if dpr is None else dpr
        w, h = image_width / dpr, image_height / dpr
        covered = PHONE_SHEET_PX if w < MOBILE_MAX_PX else 0.0
        return cls(float(w), float(h), covered)


def guess_dpr(image_width: int, image_height: int) -> float:
    """Device pixels per CSS pixel of a canvas first reported at this size: viser starts at
    the screen's ratio, capped at 2; a canvas of more than 1400 device rows (or 2200 columns)
    is taken as a high-density screen."""
    return 2.0 if max(image_width, image_height) > 2200 or image_height > 1400 else 1.0


def canvas_dpr(old: tuple[int, int], new: tuple[int, int], old_dpr: float) -> float:
    """The ratio after the canvas went from ``old`` to ``new`` device pixels: the same aspect
    means viser changed its render resolution (it lowers it when frames are slow), so the CSS
    size is unchanged; another aspect means the window changed, at the same ratio."""
    (w0, h0), (w1, h1) = old, new
    if h0 > 0 and h1 > 0 and abs(w1 / h1 - w0 / h0) <= 0.01 * (w0 / h0):
        return old_dpr * h1 / h0
    return old_dpr


@dataclasses.dataclass(frozen=True)
class Cell:
    """One item's rectangle in pixels (x0, y0 top-left) and, for a board, its square."""

    x0: float
    y0: float
    width: float
    height: float
    square: float  # side of a board's square in px (0 for the robot's cell)
    square_x0: float
    square_y0: float

    @property
    def center(self) -> tuple[float, float]:
        return (self.x0 + self.width / 2, self.y0 + self.height / 2)

    @property
    def square_center(self) -> tuple[float, float]:
        return (self.square_x0 + self.square / 2, self.square_y0 + self.square / 2)


def grid(n_items: int, vp: Viewport, key_rows: int = 0) -> list[Cell]:
    """Cells for ``n_items`` (item 0 is the robot) filling the free area, the grid shape chosen
    so that the boards' squares come out as large as possible."""
    if n_items < 1:
        raise ValueError("n_items must be at least 1")
    free_w, free_h = vp.width, vp.height - vp.covered_bottom
    mx = MARGIN_LEFT_PX + MARGIN_RIGHT_PX
    my = MARGIN_TOP_PX + MARGIN_BOTTOM_PX + KEY_ROW_PX * key_rows
    best: tuple[float, int, int] | None = None
    for cols in range(1, n_items + 1):
        rows = math.ceil(n_items / cols)
        side = min(free_w / cols - mx, free_h / rows - my)
        if best is None or side > best[0] + 1e-9:
            best = (side, cols, rows)
    assert best is not None
    side, cols, rows = best
    side = max(side, 40.0)
    cw, ch = free_w / cols, free_h / rows
    cells = []
    for i in range(n_items):
        r, c = divmod(i, cols)
        x0, y0 = c * cw, r * ch
        # the square sits centred in what its margins leave of the cell
        sx0 = x0 + MARGIN_LEFT_PX + (cw - mx - side) / 2
        sy0 = y0 + MARGIN_TOP_PX + (ch - my - side) / 2
        cells.append(Cell(x0, y0, cw, ch, side, sx0, sy0))
    return cells


@dataclasses.dataclass(frozen=True)
class ScreenPlane:
    """Camera basis: ``right`` and ``up`` span the image plane, ``toward`` points at the
    camera. Boards are placed with local x along ``right``, y along ``up``, z along
    ``toward``."""

    right: np.ndarray
    up: np.ndarray
    toward: np.ndarray

    @classmethod
    def looking(cls, toward: np.ndarray, up_hint: np.ndarray) -> ScreenPlane:
        d = np.asarray(toward, dtype=float)
        d = d / np.linalg.norm(d)
        u = np.asarray(up_hint, dtype=float)
        u = u - (u @ d) * d
        u = u / np.linalg.norm(u)
        r = np.cross(u, d)
        return cls(r, u, d)

    @property
    def rotation(self) -> np.ndarray:
        """R_world_board: columns are the board's axes in the world."""
        return np.stack([self.right, self.up, self.toward], axis=1)


@dataclasses.dataclass(frozen=True)
class ViewLayout:
    """A computed view: the camera, and the world pose of each board's lower-left corner."""

    position: np.ndarray
    look_at: np.ndarray
    up: np.ndarray
    world_per_px: float
    board_origins: list[np.ndarray]
    rotation: np.ndarray
    cells: list[Cell]
    key_columns: int = 2


def solve(
    vp: Viewport,
    plane: ScreenPlane,
    robot_center: np.ndarray,
    robot_size: float,
    board_size: float,
    n_boards: int,
    fov: float,
    key_rows: int = 0,
) -> ViewLayout:
    """Camera and board poses so that the robot (a ball of diameter ``robot_size``) and
    ``n_boards`` boards of side ``board_size`` (world units) fill the grid of :func:`grid`.

    One scale holds for the whole view: boards of ``board_size`` span ``Cell.square`` pixels;
    the robot's cell must hold ``robot_size`` as well, so the smaller ratio wins."""
    if n_boards == 1:
        cells, k = _pair(vp, robot_size / ROBOT_FILL, board_size, key_rows)
    else:
        cells = grid(1 + n_boards, vp, key_rows)
        robot_px = ROBOT_FILL * min(cells[0].width, cells[0].height)
        k = robot_size / robot_px
        if n_boards:
            k = max(board_size / cells[1].square, k)
    robot_cell = cells[0]
    dist = k * vp.height / (2.0 * math.tan(fov / 2.0))
    cx, cy = vp.width / 2, vp.height / 2

    def offset(px: tuple[float, float]) -> np.ndarray:
        return (px[0] - cx) * k * plane.right + (cy - px[1]) * k * plane.up

    c = np.asarray(robot_center, dtype=float)
    look_at = c - offset(robot_cell.center)
    origins = []
    for cell in cells[1:]:
        center = look_at + offset(cell.square_center)
        origins.append(center - 0.5 * board_size * (plane.right + plane.up))
    return ViewLayout(
        position=look_at + dist * plane.toward,
        look_at=look_at,
        up=plane.up,
        world_per_px=k,
        board_origins=origins,
        rotation=plane.rotation,
        cells=cells,
    )


def _pair(vp: Viewport, robot: float, board: float, key_rows: int) -> tuple[list[Cell], float]:
    """The robot and one board, side by side or stacked (whichever gives the larger plot),
    the robot's cell just wide (or tall) enough for it: cells and world units per pixel."""
    free_w, free_h = vp.width, vp.height - vp.covered_bottom
    mx = MARGIN_LEFT_PX + MARGIN_RIGHT_PX
    my = MARGIN_TOP_PX + MARGIN_BOTTOM_PX + KEY_ROW_PX * key_rows
    k_side = max((robot + board) / max(free_w - mx, 1.0), board / max(free_h - my, 1.0), robot / free_h)
    k_stack = max(board / max(free_w - mx, 1.0), (robot + board) / max(free_h - my, 1.0), robot / free_w)
    k = min(k_side, k_stack)
    side = board / k
    if k == k_side:
        rw = free_w - (side + mx)
        robot_cell = Cell(0.0, 0.0, rw, free_h, 0.0, 0.0, 0.0)
        bx0, by0, bw, bh = rw, 0.0, side + mx, free_h
    else:
        rh = free_h - (side + my)
        robot_cell = Cell(0.0, 0.0, free_w, rh, 0.0, 0.0, 0.0)
        bx0, by0, bw, bh = 0.0, rh, free_w, side + my
    sx0 = bx0 + MARGIN_LEFT_PX + (bw - mx - side) / 2
    sy0 = by0 + MARGIN_TOP_PX + (bh - my - side) / 2
    return [robot_cell, Cell(bx0, by0, bw, bh, side, sx0, sy0)], k


def project(
    points: np.ndarray,
    position: np.ndarray,
    look_at: np.ndarray,
    up: np.ndarray,
    fov: float,
    vp: Viewport,
) -> np.ndarray:
    """Pixel coordinates of world ``points`` (n, 3) for a pinhole camera (vertical ``fov``);
    used by the gallery's geometric checks."""
    f = np.asarray(look_at, float) - np.asarray(position, float)
    plane = ScreenPlane.looking(-f, np.asarray(up, float))
    rel = np.asarray(points, float) - np.asarray(position, float)
    depth = rel @ (-plane.toward)
    scale = vp.height / (2.0 * math.tan(fov / 2.0))
    x = vp.width / 2 + scale * (rel @ plane.right) / depth
    y = vp.height / 2 - scale * (rel @ plane.up) / depth
    return np.stack([x, y], axis=-1)

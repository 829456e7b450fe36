"""The lab's screen layout (pure geometry): grids fill the free canvas, boards placed face-on
project to squares of the planned size, at the planned place."""

from __future__ import annotations

import numpy as np
import pytest

from app.lab import layout


@pytest.mark.parametrize("n_boards", [0, 1, 2, 4, 6])
@pytest.mark.parametrize(
    ("vp", "toward", "up"),
    [
        (layout.Viewport(1076, 900), (0.0, 0.0, 1.0), (0.0, 1.0, 0.0)),
        (layout.Viewport(1076, 900), (1.8, -2.2, 1.4), (0.0, 0.0, 1.0)),
        (layout.Viewport(390, 844, layout.PHONE_SHEET_PX), (0.0, 0.0, 1.0), (0.0, 1.0, 0.0)),
    ],
    ids=["desktop-top", "desktop-oblique", "phone"],
)
def test_boards_project_to_their_planned_squares(vp, toward, up, n_boards):
    plane = layout.ScreenPlane.looking(np.array(toward), np.array(up))
    fov = np.deg2rad(50.0)
    lay = layout.solve(vp, plane, np.array([0.3, -0.2, 0.1]), 2.0, 2.0, n_boards, fov, key_rows=2)
    free = layout.Viewport(vp.width, vp.height - vp.covered_bottom)
    R = lay.rotation
    np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-12)
    for origin, cell in zip(lay.board_origins, lay.cells[1:], strict=True):
        corners = origin + np.array([[0, 0, 0], [2, 0, 0], [2, 2, 0], [0, 2, 0]], float) @ R.T
        px = layout.project(corners, lay.position, lay.look_at, lay.up, fov, vp)
        side = 2.0 / lay.world_per_px
        # face-on: a square of the planned side (no perspective skew), centred in its slot
        np.testing.assert_allclose(np.ptp(px, axis=0), [side, side], rtol=1e-9)
        np.testing.assert_allclose(px.mean(axis=0), cell.square_center, atol=1e-6)
        assert side <= cell.square + 1e-9
        assert px[:, 0].min() - layout.MARGIN_LEFT_PX >= -1e-6
        assert px[:, 1].max() + layout.MARGIN_BOTTOM_PX <= free.height + 1e-6
    # the robot's centre falls on its cell's centre
    c = layout.project(np.array([[0.3, -0.2, 0.1]]), lay.position, lay.look_at, lay.up, fov, vp)[0]
    np.testing.assert_allclose(c, lay.cells[0].center, atol=1e-6)


def test_grid_cells_tile_the_free_area_without_overlap():
    vp = layout.Viewport(1076, 900)
    cells = layout.grid(5, vp, key_rows=3)
    assert len(cells) == 5
    assert {(c.width, c.height) for c in cells} == {(1076 / 3, 450.0)}  # 3 x 2 beats 5 x 1
    for i, a in enumerate(cells):
        for b in cells[i + 1 :]:
            assert a.x0 + a.width <= b.x0 + 1e-9 or b.x0 + b.width <= a.x0 + 1e-9 or a.y0 != b.y0
    assert all(c.square >= 220 for c in cells)


def test_viewport_from_canvas():
    assert layout.Viewport.from_canvas(1076, 900) == layout.Viewport(1076, 900, 0.0)
    assert layout.Viewport.from_canvas(2152, 1800) == layout.Viewport(1076, 900, 0.0)  # dpr 2
    phone = layout.Viewport.from_canvas(390, 844)
    assert phone.covered_bottom == layout.PHONE_SHEET_PX and phone.portrait
    with pytest.raises(ValueError, match="n_items"):
        layout.grid(0, phone)


def test_render_resolution_changes_keep_the_css_viewport():
    # viser lowers the canvas resolution when frames are slow: same aspect, same CSS size
    assert layout.canvas_dpr((1076, 900), (807, 675), 1.0) == 0.75
    assert layout.Viewport.from_canvas(807, 675, dpr=0.75) == layout.Viewport(1076, 900, 0.0)
    # a resized window (another aspect) keeps the ratio
    assert layout.canvas_dpr((1076, 900), (800, 900), 1.0) == 1.0

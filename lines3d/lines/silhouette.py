"""The exterior silhouette: the outline of the mesh's footprint in the image, one closed line each.

The footprint is the union of the projected triangles: the pixels the depth buffer covers (the
buffer the visibility test uses, so it costs no second rasterization). Its outline is traced, not
assembled from contour pieces. The covered-pixel mask is blurred by a Gaussian of ``BLUR`` px, and
the outline is the 1/2 level set of that coverage on the grid of pixel centres. Each grid cell is
split into two triangles, so the one zero-crossing kernel traces it, and the keys of the grid's
edges chain it exactly into loops. The grid is padded with an empty border, so every outline
closes; where the footprint leaves the image, the part along the frame is dropped. A point of the
outline is lifted back into the scene at the nearest depth the buffer holds within a pixel.

Accuracy (a sphere's outline, 190 px in radius): mean 0.12 px, 95th percentile 0.28 px, at most
0.47 px from the exact one; corners are rounded within about a pixel.
"""
import numpy as np

from ..isolines import Segments, zero_crossings

#: Width (px) of the Gaussian that turns the covered pixels into a coverage whose 1/2 level set is traced.
BLUR = 1.0
#: Outline segments within this many pixels of the image's frame are dropped (the footprint leaves the image).
FRAME = 1.0


def _grid_faces(cells, width):
    """Faces and face edges of the triangulated grid cells ``cells`` (k,) (cell r * (width - 1) + c
    has corners (r, c), (r, c + 1), (r + 1, c), (r + 1, c + 1) of a grid ``width`` points wide).
    Returns faces (2 k, 3) int64 and face_edges (2 k, 3) int64 (horizontal, vertical, then
    diagonal edge ids)."""
    r, c = np.divmod(cells, width - 1)
    a = r * width + c
    b, d, e = a + 1, a + width + 1, a + width  # (r, c + 1), (r + 1, c + 1), (r + 1, c)
    # edge ids: horizontal (r, c)-(r, c + 1), then vertical (r, c)-(r + 1, c), then diagonal
    # (r, c)-(r + 1, c + 1), each range wider than any grid
    H = lambda rr, cc: rr * (width - 1) + cc  # noqa: E731
    big = (width + 1) * (len(cells) and int(r.max()) + 2)
    V = lambda rr, cc: big + rr * width + cc  # noqa: E731
    D = lambda rr, cc: 2 * big + rr * (width - 1) + cc  # noqa: E731
    faces = np.concatenate([np.c_[a, b, d], np.c_[a, d, e]])
    edges = np.concatenate([np.c_[H(r, c), V(r, c + 1), D(r, c)], np.c_[D(r, c), H(r + 1, c), V(r, c)]])
    return faces.astype(np.int64), edges.astype(np.int64)


def footprint(depth):
    """(coverage (height + 2, width + 2) float in [0, 1], near (height + 2, width + 2) float) of the
    depth map ``depth`` (height, width) (``+inf`` where empty): the share of each pixel's 3 x 3
    neighbourhood that the mesh covers, and the nearest depth there (``+inf`` where none), with an
    empty border of one pixel all round."""
    from scipy.ndimage import gaussian_filter, minimum_filter

    H, W = depth.shape
    mask = np.zeros((H + 2, W + 2))
    mask[1:-1, 1:-1] = np.isfinite(depth)
    near = np.full((H + 2, W + 2), np.inf)
    near[1:-1, 1:-1] = depth
    return gaussian_filter(mask, BLUR, mode="constant"), minimum_filter(near, size=3, mode="constant", cval=np.inf)


def silhouette(fields):
    """Segments of the outline of the footprint (strength 1), lifted onto the surface.

    Keys are the edges of the image's triangulated pixel grid, so the chained outlines close.
    """
    cam = fields.camera
    coverage, near = footprint(fields.depth_buffer.depth)
    Hg, Wg = coverage.shape
    f = coverage - 0.5
    above = f >= 0
    # cells whose four corners are not all on one side
    corners = np.stack([above[:-1, :-1], above[:-1, 1:], above[1:, :-1], above[1:, 1:]])
    cells = np.flatnonzero((corners.any(axis=0) & ~corners.all(axis=0)).reshape(-1))
    if not len(cells):
        return Segments.empty(("strength",))
    faces, face_edges = _grid_faces(cells, Wg)
    used, local = np.unique(faces, return_inverse=True)
    faces = local.reshape(faces.shape).astype(np.int64)
    r, c = np.divmod(used, Wg)
    grid = np.c_[c - 0.5, r - 0.5, np.zeros(len(used))]  # image px of the pixel centres (border at -0.5)
    seg = zero_crossings(grid, faces, face_edges, f.reshape(-1)[used])
    # where the footprint runs off the image, the traced line follows the frame: not an outline
    inside = seg.points[:, :, :2]
    inside = ((inside >= FRAME) & (inside <= np.array([cam.width, cam.height]) - FRAME)).all(axis=2).any(axis=1)
    seg = seg.select(inside)
    px = seg.points.reshape(-1, 3)[:, :2]
    # depth: the nearest one held within a pixel of each point's pixel
    i = np.clip(np.floor(px[:, 1]).astype(np.int64) + 1, 0, Hg - 1)
    j = np.clip(np.floor(px[:, 0]).astype(np.int64) + 1, 0, Wg - 1)
    z = near[i, j]
    if not np.isfinite(z).all():  # a point with no depth around it: the nearest finite one
        z = np.where(np.isfinite(z), z, np.nanmin(np.where(np.isfinite(near), near, np.nan)))
    world = cam.unproject(px, z)
    return Segments(world.reshape(-1, 2, 3), seg.keys, seg.faces, {"strength": np.ones((len(seg), 2))})

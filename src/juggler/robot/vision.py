"""Vision: binary images -> ball position (x, y, z, t) in paddle coordinates.

The paper's vision model: threshold the image, average the locations of the bright pixels
(the centroid), and map the two cameras' centroids into paddle coordinates with an
**orthographic** projection. Each nominal camera ``c`` with centre ``o_c`` and axes
(right ``r_c``, down ``d_c``) gives two linear equations in the ball position ``p``:

    r_c . (p - o_c) = s (u_c - u0),    d_c . (p - o_c) = s (v_c - v0)

with ``s`` metres per pixel and ``(u0, v0)`` the image centre. The pixels per side are read
off the images themselves (a camera of 512 px delivers 512 x 512 images); the field of view
and the cameras' nominal poses are the robot's configuration, and a world whose cameras
differ from them has a calibration error the robot does not know of. The four equations of the two
cameras are solved by least squares, ``p = A^+ b`` (A is constant, so A^+ is precomputed).
The true cameras have perspective and pose errors; this model does not know.
"""

from __future__ import annotations

import numpy as np

from juggler import geometry
from juggler.interface import CameraFrame
from juggler.robot.config import RobotConfig


def centroid_px(image: np.ndarray) -> np.ndarray | None:
    """Centroid (u, v) of the bright pixels; a pixel (i, j) is centred at (j + 0.5, i + 0.5).

    u = sum_j j n_j / N + 0.5 with n_j the bright pixels of column j and N all of them (and v
    alike over rows). The sums are of whole numbers, exact, so this equals the mean of the
    bright pixels' indices to the last bit.

    Only the band of rows from the first bright pixel to the last is looked at (found with a
    byte search, a few microseconds): a frame's ball covers a few hundred of its 65,536
    pixels, and counting per row and column over the whole image cost ~60 us a frame, the
    largest item of the robot's per-frame work. Within the band, the bright pixels' flat
    indices k give columns k mod width and rows i0 + k div width, and with S = sum k and
    C = sum (k mod width), the row sum is (S - C) / width: whole numbers throughout.
    """
    raw = np.ascontiguousarray(image, dtype=bool).tobytes()
    first = raw.find(1)
    if first < 0:
        return None
    width = image.shape[1]
    top = first // width
    band = np.frombuffer(raw, dtype=bool, count=(raw.rfind(1) // width + 1 - top) * width,
                         offset=top * width)
    (index,) = band.nonzero()  # on booleans: several times faster than on bytes
    total = index.size
    column_sum = int((index % width).sum())
    row_sum = (int(index.sum()) - column_sum) // width
    u = column_sum / total + 0.5
    v = (row_sum + top * total) / total + 0.5
    return np.array([u, v])


class Vision:
    """The robot's orthographic two-camera vision model."""

    def __init__(self, config: RobotConfig) -> None:
        self._field_of_view_m = config.camera_field_of_view_m
        self._set_resolution(config.camera_resolution_px)
        rows, offsets = [], []
        for name in geometry.CAMERAS:
            centre, axes = geometry.camera_nominal_pose(name)
            for k in (0, 1):
                rows.append(axes[:, k])
                offsets.append(axes[:, k] @ centre)
        self._pinv = np.linalg.pinv(np.array(rows))
        self._offset_pairs = [(float(offsets[i]), float(offsets[i + 1]))
                              for i in range(0, len(offsets), 2)]
        self._waiting: dict[float, dict[str, np.ndarray | None]] = {}

    def _set_resolution(self, resolution_px: int) -> None:
        """Scale and centre for images of ``resolution_px`` pixels a side."""
        self.resolution_px = resolution_px
        self.metres_per_px = self._field_of_view_m / resolution_px
        self.image_centre_px = np.full(2, 0.5 * resolution_px)
        self._image_centre = tuple(self.image_centre_px.tolist())

    def locate(self, centroids: dict[str, np.ndarray]) -> np.ndarray:
        """Ball position (3,) from the two cameras' centroids (u, v) in pixels."""
        # The right-hand side in floats, elementwise as numpy would compute it (it runs for
        # every frame pair); the solve stays numpy's.
        s, (u0, v0) = self.metres_per_px, self._image_centre
        b = []
        for name, (offset_u, offset_v) in zip(geometry.CAMERAS, self._offset_pairs,
                                              strict=True):
            u, v = np.asarray(centroids[name], dtype=float).tolist()
            b += [(u - u0) * s + offset_u, (v - v0) * s + offset_v]
        return self._pinv @ np.array(b)

    def add_frame(self, frame: CameraFrame) -> tuple[float, np.ndarray] | None:
        """Take one frame; when both cameras' frames of an instant are in, return
        ``(timestamp_s, position_m)`` (None if the ball was not seen in both)."""
        if frame.image.shape[1] != self.resolution_px:  # the images say how many pixels
            self._set_resolution(frame.image.shape[1])
        slot = self._waiting.setdefault(frame.timestamp_s, {})
        slot[frame.camera] = centroid_px(frame.image)
        if len(slot) < len(geometry.CAMERAS):
            return None
        del self._waiting[frame.timestamp_s]
        if any(c is None for c in slot.values()):
            return None
        return frame.timestamp_s, self.locate(slot)  # type: ignore[arg-type]

    def reset(self) -> None:
        self._waiting.clear()

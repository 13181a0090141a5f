"""The sensor model the visibility is computed for (:class:`SensorConfig`): headings, field of view,
range limits, and the exact or the beam model."""

from __future__ import annotations

import dataclasses

from jaxlidar.validation import check_int, check_real


@dataclasses.dataclass(frozen=True)
class SensorConfig:
    """Static sensor model (hashable: it is baked into tables and compiled code).

    n_dirs: number of discrete headings (paper: 24, i.e. 15 degrees apart), >= 1.
    fov_deg: field of view in degrees, in (0, 360] (paper: 70.4).
    max_range: range limit in cells, > 0, or None for unlimited (paper room: 3 m = 60 cells, so the
        limit never binds; the default is unlimited).
    min_range: blind zone in cells, >= 0 (and < max_range): a cell whose centre is closer than
        this to the sensor's is not seen, the sensor's own cell included (distance 0) whenever
        min_range > 0. The default 0 is the paper's sensor, which sees its own cell.
    beam_step_deg: None (default) for the exact per-cell line of sight of Eq. 1; a number for the
        beam model: beams every beam_step_deg degrees (it must divide 360 / n_dirs, so that every
        heading's fan is centred on a beam), each seeing the cells it enters until its first
        obstacle (see :func:`jaxlidar.visibility.geometry.beam_cells`), within the same range limits.
    """

    n_dirs: int = 24
    fov_deg: float = 70.4
    max_range: float | None = None
    min_range: float = 0.0
    beam_step_deg: float | None = None

    def __post_init__(self):
        check_int(self.n_dirs, "n_dirs", 1)
        object.__setattr__(self, "fov_deg", check_real(self.fov_deg, "fov_deg", 0.0, 360.0, low_open=True))
        if self.max_range is not None:
            object.__setattr__(
                self,
                "max_range",
                check_real(self.max_range, "max_range", 0.0, float("inf"), low_open=True, high_open=True),
            )
        object.__setattr__(
            self, "min_range", check_real(self.min_range, "min_range", 0.0, float("inf"), high_open=True)
        )
        if self.max_range is not None and self.min_range >= self.max_range:
            raise ValueError(
                f"min_range must be < max_range, got min_range {self.min_range} >= max_range {self.max_range}"
            )
        if self.beam_step_deg is not None:
            step = check_real(self.beam_step_deg, "beam_step_deg", 0.0, 360.0 / self.n_dirs, low_open=True)
            per_heading = 360.0 / self.n_dirs / step
            # the count first: a step of 1e-300 degrees makes per_heading infinite, which round() refuses
            if per_heading * self.n_dirs > 36_000.5 or abs(per_heading - round(per_heading)) > 1e-9 * per_heading:
                raise ValueError(
                    f"beam_step_deg must divide the heading step 360 / n_dirs = {360.0 / self.n_dirs:g} degrees "
                    f"into at most {36_000 // self.n_dirs} beams (e.g. 1, 0.5 or 0.25), got {self.beam_step_deg}"
                )
            object.__setattr__(self, "beam_step_deg", step)


def check_sensor(cfg) -> None:
    if not isinstance(cfg, SensorConfig):
        raise ValueError(f"sensor config must be a SensorConfig, got {type(cfg).__name__}")

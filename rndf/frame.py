"""The local metric frame the planner works in.

Choice: a **transverse Mercator projection (``+proj=tmerc``, the exact Poder/Engsager
ellipsoidal algorithm of PROJ) on the WGS84 ellipsoid with scale factor 1, its central meridian and
origin at the midpoint of the map's latitude/longitude bounding box** (rounded to 1e-6 degrees;
the parser leaves points more than 1 degree from the median point out of the box).
x points east, y north, in metres; heading angles are measured counter-clockwise from +x (ENU yaw).

Why: the map is conformal (angles and headings are true), and the scale error grows only as
``x^2 / (2 R^2)`` with the east-west distance x from the centre (R = 6371 km): 1.2e-7 at 5 km,
i.e. under 1 mm over the few kilometres an Urban Challenge map spans (Victorville is about 3 km
across); grid north is within 0.02 degrees of true north there. An azimuthal equidistant
projection is equally accurate (4e-7 at 10 km) but four times slower in PROJ; a UTM zone has a
4e-4 scale error at its central meridian and breaks at zone boundaries; an equirectangular
approximation errs by metres over a few kilometres.

Files in local x/y metres (Team Cornell's synthetic "arbiter" samples) get a ``local_xy`` frame:
the file's first coordinate column is x (east) and the second y (north), used as they are; such a
frame has no geodetic anchor and :meth:`LocalFrame.to_wgs84` refuses it. See
:func:`looks_local_xy` for the detection rule.

All points of a file are projected in one vectorised pyproj call.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

import numpy as np
import pyproj

FrameKind = Literal["tmerc", "local_xy"]

#: a geodetic map must have this share of its points within ``LOCAL_XY_RADIUS`` of the median
GEODETIC_SHARE = 0.9
#: "degrees" radius around the median point; 1 degree is 111 km, far beyond any RNDF
LOCAL_XY_RADIUS = 1.0


def looks_local_xy(first: np.ndarray, second: np.ndarray) -> bool:
    """Decide whether coordinate columns are local x/y metres rather than lat/lon degrees.

    Rule: a geodetic RNDF covers at most a few kilometres, so at least 90 % of its points lie
    within 1 degree (111 km) of the median point. A map in metres spreads over tens to hundreds of
    "degrees" around its median (no road network fits within 1 m). An empty file is geodetic.
    """
    if first.size == 0:
        return False
    m1 = float(np.median(first))
    m2 = float(np.median(second))
    near = (np.abs(first - m1) <= LOCAL_XY_RADIUS) & (np.abs(second - m2) <= LOCAL_XY_RADIUS)
    return bool(near.mean() < GEODETIC_SHARE)


@dataclass(frozen=True)
class LocalFrame:
    """A local east-north metric frame.

    kind: ``"tmerc"`` (transverse Mercator centred at ``lat0_deg, lon0_deg``) or ``"local_xy"``
        (the file already holds metres; the transforms are the identity and there is no geodetic
        anchor: ``lat0_deg``/``lon0_deg`` are None).
    """

    kind: FrameKind
    lat0_deg: float | None = None
    lon0_deg: float | None = None
    _transformer: list = field(default_factory=list, init=False, repr=False, compare=False)

    @classmethod
    def centred_on(cls, lat_deg: np.ndarray, lon_deg: np.ndarray) -> LocalFrame:
        """A tmerc frame centred on the bounding-box midpoint of the given points (degrees)."""
        if lat_deg.size == 0:
            return cls("tmerc", 0.0, 0.0)
        lat0 = round(float(lat_deg.min() + lat_deg.max()) / 2.0, 6)
        lon0 = round(float(lon_deg.min() + lon_deg.max()) / 2.0, 6)
        return cls("tmerc", lat0, lon0)

    @classmethod
    def local_xy(cls) -> LocalFrame:
        """The identity frame of a file given in local x/y metres."""
        return cls("local_xy")

    @property
    def is_geodetic(self) -> bool:
        """True when the frame is anchored to WGS84 (``to_wgs84`` works)."""
        return self.kind == "tmerc"

    @property
    def proj_string(self) -> str | None:
        """The PROJ definition of the projection (None for ``local_xy``)."""
        if self.kind != "tmerc":
            return None
        return (
            f"+proj=tmerc +lat_0={self.lat0_deg} +lon_0={self.lon0_deg} +k_0=1 +ellps=WGS84 "
            "+x_0=0 +y_0=0 +units=m"
        )

    def _tr(self) -> pyproj.Transformer:
        if not self._transformer:
            pipeline = (
                "+proj=pipeline +step +proj=unitconvert +xy_in=deg +xy_out=rad "
                f"+step {self.proj_string}"
            )
            self._transformer.append(pyproj.Transformer.from_pipeline(pipeline))
        return self._transformer[0]

    def to_local(self, lat_deg, lon_deg) -> tuple[np.ndarray, np.ndarray]:
        """WGS84 latitude/longitude [deg] (scalars or arrays) to local (x east, y north) [m].

        For a ``local_xy`` frame the inputs are taken as (x, y) and returned unchanged.
        """
        a = np.asarray(lat_deg, dtype=float)
        b = np.asarray(lon_deg, dtype=float)
        if self.kind == "local_xy":
            return a.copy(), b.copy()
        x, y = self._tr().transform(b, a)
        return np.asarray(x, dtype=float), np.asarray(y, dtype=float)

    def to_wgs84(self, x_m, y_m) -> tuple[np.ndarray, np.ndarray]:
        """Local (x, y) [m] to WGS84 (latitude, longitude) [deg].

        Raises ValueError for a ``local_xy`` frame, which has no geodetic anchor.
        """
        if self.kind == "local_xy":
            raise ValueError(
                "this map is in local x/y metres (no geodetic anchor); "
                "WGS84 coordinates are not available"
            )
        x = np.asarray(x_m, dtype=float)
        y = np.asarray(y_m, dtype=float)
        lon, lat = self._tr().transform(x, y, direction="INVERSE")
        return np.asarray(lat, dtype=float), np.asarray(lon, dtype=float)

    def describe(self) -> str:
        """One line for reports: the projection and its centre."""
        if self.kind == "local_xy":
            return "local x/y metres from the file (no geodetic anchor)"
        return f"transverse Mercator (WGS84, k0=1) centred at {self.lat0_deg}, {self.lon0_deg}"

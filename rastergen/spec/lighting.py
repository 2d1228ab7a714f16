"""``LightingSpec``: where and when the photographs are taken, so the sun can be placed.

The sun's position comes from the place (latitude, longitude) and the time; a run
draws a date in ``date_range`` and a local clock time in ``hour_range`` (civil time
at ``utc_offset_hours``), or uses the fixed ``when``. ``rastergen.scene.solar`` turns
the spec into a sun and a sky. Defaults: Mexico City (the 2017 Puebla earthquake).

The sky of each survey is a CIE general sky type (ISO 15469: 1-5 overcast, 6-10 partly
cloudy, 11-15 clear) drawn from ``sky_types``, or, without it, type 1 (overcast, with
``overcast_probability``) or type 12 (clear); over it a cloud layer whose cover is drawn
in ``cloud_cover``.
"""

from __future__ import annotations

import datetime as dt
from typing import Annotated, Any

from pydantic import Field, field_validator, model_validator

from rastergen.core.sky import CIE_GROUPS, CIE_TYPES
from rastergen.spec.building import FieldProblem, SpecModel

IsoDate = Annotated[str, Field(pattern=r"^\d{4}-\d{2}-\d{2}$", description="'YYYY-MM-DD'")]
Hour = Annotated[float, Field(ge=0, le=24, allow_inf_nan=False)]
Share = Annotated[float, Field(ge=0, le=1, allow_inf_nan=False)]
SkyTypeItem = int | str
_SKY_TYPES_ALLOWED = (
    "a CIE type 1..15, a range 'a-b', a group name ("
    + ", ".join(CIE_GROUPS)
    + ", all), or a list of these"
)


def _sky_type_item(item: SkyTypeItem) -> tuple[int, ...] | None:
    """The CIE types one ``sky_types`` entry names, or None if it names none."""
    if isinstance(item, bool):
        return None
    if isinstance(item, int):
        return (item,) if item in CIE_TYPES else None
    text = item.strip().lower()
    if text == "all":
        return tuple(CIE_TYPES)
    if text in CIE_GROUPS:
        return CIE_GROUPS[text]
    lo, sep, hi = text.partition("-")
    if sep and lo.strip().isdigit() and hi.strip().isdigit():
        a, b = int(lo), int(hi)
        if a in CIE_TYPES and b in CIE_TYPES and a <= b:
            return tuple(range(a, b + 1))
    if text.isdigit() and int(text) in CIE_TYPES:
        return (int(text),)
    return None


def _iso_text(value: Any) -> Any:
    """YAML reads unquoted ISO dates and timestamps as date objects: accept them as text."""
    if isinstance(value, dt.datetime):
        return value.isoformat()
    if isinstance(value, dt.date):
        return value.isoformat()
    return value


class LightingSpec(SpecModel):
    latitude: float = Field(19.4326, ge=-90, le=90, allow_inf_nan=False, description="deg, N+")
    longitude: float = Field(
        -99.1332, ge=-180, le=180, allow_inf_nan=False, description="deg, east positive"
    )
    utc_offset_hours: float = Field(
        -6.0, ge=-14, le=14, allow_inf_nan=False, description="local civil time minus UTC"
    )
    date_range: list[IsoDate] = Field(
        ["2017-01-01", "2017-12-31"],
        min_length=2,
        max_length=2,
        description="first and last day (inclusive) a photograph may be taken",
    )
    hour_range: list[Hour] = Field(
        [9.0, 17.0], min_length=2, max_length=2, description="local clock hours [from, to]"
    )
    overcast_probability: float = Field(0.3, ge=0, le=1, allow_inf_nan=False)
    min_elevation_deg: float = Field(
        15.0, ge=0, lt=90, allow_inf_nan=False, description="redraw while the sun is lower"
    )
    when: str | None = Field(
        None,
        description="fixed ISO datetime with offset, e.g. '2017-09-19T13:14:00-05:00'; "
        "overrides the random date and hour",
    )
    sky_types: SkyTypeItem | list[SkyTypeItem] | None = Field(
        None,
        description="CIE general sky types a survey draws from (uniformly): a type 1..15, "
        "a range '6-10', a group (overcast = 1-5, partly_cloudy = 6-10, clear = 11-15, "
        "all), or a list of these; unset: type 1 with overcast_probability, else type 12",
    )
    cloud_cover: list[Share] | None = Field(
        None,
        min_length=2,
        max_length=2,
        description="[min, max] share of the cloud layer covered, drawn per survey; unset: "
        "by the type's group (partly cloudy 0.2-0.7, overcast and clear 0)",
    )
    cloud_softness: float = Field(
        0.5, ge=0, le=2, allow_inf_nan=False, description="cloud edge width (noise std devs)"
    )
    cloud_size_m: float = Field(
        1000.0, gt=0, le=100000, allow_inf_nan=False, description="largest cloud features (m)"
    )
    cloud_height_m: float = Field(
        1500.0, gt=0, le=20000, allow_inf_nan=False, description="cloud layer height (m)"
    )

    @field_validator("date_range", mode="before")
    @classmethod
    def _dates_as_text(cls, value: Any) -> Any:
        if isinstance(value, list):
            return [_iso_text(v) for v in value]
        return value

    @field_validator("when", mode="before")
    @classmethod
    def _when_as_text(cls, value: Any) -> Any:
        return _iso_text(value)

    @model_validator(mode="after")
    def _check(self) -> LightingSpec:
        days = []
        for i, text in enumerate(self.date_range):
            try:
                days.append(dt.date.fromisoformat(text))
            except ValueError:
                raise FieldProblem(
                    f"date_range.{i}", f"{text!r} is not a calendar date 'YYYY-MM-DD'"
                ) from None
        if days[0] > days[1]:
            raise FieldProblem(
                "date_range",
                f"{self.date_range}: the first day is after the last; allowed: start <= end",
            )
        if self.hour_range[0] > self.hour_range[1]:
            raise FieldProblem(
                "hour_range", f"{self.hour_range}: allowed: from <= to, within 0..24"
            )
        self._check_sky()
        if self.when is not None:
            try:
                when = dt.datetime.fromisoformat(self.when)
            except ValueError:
                raise FieldProblem(
                    "when", f"{self.when!r} is not an ISO datetime 'YYYY-MM-DDTHH:MM[:SS]+HH:MM'"
                ) from None
            if when.tzinfo is None or when.utcoffset() is None:
                raise FieldProblem(
                    "when", f"{self.when!r} has no UTC offset; add one, e.g. '-06:00' or 'Z'"
                )
        return self

    def _check_sky(self) -> None:
        if self.sky_types is not None:
            items = self.sky_types if isinstance(self.sky_types, list) else [self.sky_types]
            if not items:
                raise FieldProblem("sky_types", f"[] is empty; allowed: {_SKY_TYPES_ALLOWED}")
            for i, item in enumerate(items):
                if _sky_type_item(item) is None:
                    where = f"sky_types.{i}" if isinstance(self.sky_types, list) else "sky_types"
                    raise FieldProblem(
                        where, f"{item!r} is not a CIE sky type; allowed: {_SKY_TYPES_ALLOWED}"
                    )
            if "overcast_probability" in self.model_fields_set:
                raise FieldProblem(
                    "overcast_probability",
                    "is set together with sky_types, which decides the overcast skies "
                    "(types 1-5); allowed: one of the two",
                )
        if self.cloud_cover is not None and self.cloud_cover[0] > self.cloud_cover[1]:
            raise FieldProblem(
                "cloud_cover", f"{self.cloud_cover}: allowed: min <= max, within 0..1"
            )

    def allowed_sky_types(self) -> tuple[int, ...]:
        """The CIE types ``sky_types`` allows, ascending without repeats; () if unset."""
        if self.sky_types is None:
            return ()
        items = self.sky_types if isinstance(self.sky_types, list) else [self.sky_types]
        found = {t for item in items for t in (_sky_type_item(item) or ())}
        return tuple(sorted(found))

    def days(self) -> tuple[dt.date, dt.date]:
        """The first and last day of ``date_range``."""
        first, last = (dt.date.fromisoformat(t) for t in self.date_range)
        return first, last

    def tz(self) -> dt.timezone:
        """Local civil time zone at ``utc_offset_hours``."""
        return dt.timezone(dt.timedelta(hours=self.utc_offset_hours))

    def fixed_when(self) -> dt.datetime | None:
        """``when`` as an aware datetime, or None."""
        return None if self.when is None else dt.datetime.fromisoformat(self.when)

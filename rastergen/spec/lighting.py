"""``LightingSpec``: where and when the photographs are taken, so the sun can be placed.

The sun's position comes from the place (latitude, longitude) and the time; a run
draws a date in ``date_range`` and a local clock time in ``hour_range`` (civil time
at ``utc_offset_hours``), or uses the fixed ``when``. ``rastergen.scene.solar`` turns
the spec into a sun and a sky. Defaults: Mexico City (the 2017 Puebla earthquake).
"""

from __future__ import annotations

import datetime as dt
from typing import Annotated, Any

from pydantic import Field, field_validator, model_validator

from rastergen.spec.building import FieldProblem, SpecModel

IsoDate = Annotated[str, Field(pattern=r"^\d{4}-\d{2}-\d{2}$", description="'YYYY-MM-DD'")]
Hour = Annotated[float, Field(ge=0, le=24, allow_inf_nan=False)]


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

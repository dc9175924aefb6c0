"""The assembled frame as numpy columns: what :func:`~.assemble.assemble_table` hands on.

A :class:`FrameTable` holds the same rows, columns, events and metadata as a :class:`Frame`,
without pandas: the float columns are the rows of one 2-D block (the block pandas would
build anyway), text columns object arrays. ``ingest`` validates it, selects its time range
and writes it to Parquet as it is, so a log -> Parquet conversion never imports pandas
(0.35-0.4 s of a 1-h tlog's ~1.2 s whole process, issue 16); every analysis stage gets the
pandas :class:`Frame` from :meth:`FrameTable.to_frame`, built without copying the block.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import TYPE_CHECKING, Any

import numpy as np

from .core import Frame, FrameMeta

if TYPE_CHECKING:
    import pandas as pd

#: event record fields, in order: t_s [s since the log's start], kind, text, source
EVENT_FIELDS = ("t_s", "kind", "text", "source")

Event = tuple[float, str, str, str]


@dataclass(frozen=True)
class FrameTable:
    """Rows of one frame as columns. ``block[i]`` is float column ``floats[i]`` (float64, NaN
    where not sampled); ``texts`` the text columns (object arrays, None where not sampled);
    ``names`` the column order; ``events`` (t_s, kind, text, source) in time order."""

    names: tuple[str, ...]
    floats: tuple[str, ...]
    block: np.ndarray
    texts: dict[str, np.ndarray]
    events: tuple[Event, ...] = ()
    meta: FrameMeta = FrameMeta()

    @property
    def column_names(self) -> list[str]:
        return list(self.names)

    def column(self, name: str) -> np.ndarray:
        if name in self.texts:
            return self.texts[name]
        return self.block[self.floats.index(name)]

    @property
    def n_rows(self) -> int:
        return int(self.block.shape[1])

    @property
    def t(self) -> np.ndarray:
        """t_s [s], seconds since the log's start."""
        return self.column("t_s")

    @property
    def duration_s(self) -> float:
        t = self.t
        return float(t[-1] - t[0]) if t.size else 0.0

    def with_meta(self, **changes: Any) -> FrameTable:
        return replace(self, meta=replace(self.meta, **changes))

    def take(self, rows: np.ndarray, events: np.ndarray | None = None) -> FrameTable:
        """The rows where ``rows`` (bool) is True, and the events where ``events`` is."""
        ev = self.events if events is None else tuple(e for e, k in zip(self.events, events) if k)
        return replace(self, block=self.block[:, rows], texts={k: v[rows] for k, v in self.texts.items()},
                       events=ev)

    def event_records(self) -> list[dict[str, Any]]:
        """Events as dicts (NaN -> None), as stored in a saved frame's metadata."""
        return [{k: (None if isinstance(v, float) and v != v else v) for k, v in zip(EVENT_FIELDS, e)}
                for e in self.events]

    def to_frame(self) -> Frame:
        """The pandas :class:`Frame` (the float block becomes the DataFrame's block, uncopied)."""
        import pandas as pd

        data = pd.DataFrame(self.block.T, columns=list(self.floats), copy=False)
        for i, name in enumerate(self.names):
            if name in self.texts:
                data.insert(i, name, self.texts[name])
        return Frame(data=data, events=events_frame(self.events), meta=self.meta)


def events_frame(events) -> pd.DataFrame:
    """(t_s, kind, text, source) tuples as the events DataFrame of a :class:`Frame`."""
    from .core import empty_events

    if not events:
        return empty_events()
    import pandas as pd

    ev = pd.DataFrame(list(events), columns=list(EVENT_FIELDS))
    ev["t_s"] = ev["t_s"].astype(float)
    return ev


__all__ = ["EVENT_FIELDS", "Event", "FrameTable", "events_frame"]

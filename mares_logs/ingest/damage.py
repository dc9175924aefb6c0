"""What an ingested frame lost to damage, as one-line warnings for every command that
reads a log (``fdi`` printed none even when ``info`` reported damage: issue 17)."""

from __future__ import annotations

from typing import Any

#: decoder skip reasons that are choices or dialect limits, not damage
NOT_DAMAGE = frozenset({"topic_not_requested", "other_source", "attachment_not_read", "unknown_msgid",
                        "message_too_large"})  # e.g. camera images: a size limit, not damage


def input_damage(ingest_report: dict[str, Any]) -> list[str]:
    """Warnings for a frame's ``meta.ingest_report``: partial file, records skipped as
    corrupt, bad timestamps and out-of-range samples dropped (empty for an intact log)."""
    out = []
    dec = ingest_report.get("decode") or {}
    if dec.get("stopped_early"):
        at = f" at byte {dec['stopped_at_byte']}" if dec.get("stopped_at_byte") is not None else ""
        out.append(f"input damaged: reading stopped{at} "
                   f"({dec.get('stop_reason') or 'damage'}); only the intact part before it was analysed")
    skipped = {k: v for k, v in (dec.get("skipped") or {}).items() if k not in NOT_DAMAGE and v}
    if skipped:
        out.append("input damaged: skipped while decoding: " + ", ".join(f"{k} {v}" for k, v in skipped.items()))
    per_col = {c: int(r.get("outlier_times", 0)) + int(r.get("nonfinite_time", 0))
               for c, r in (ingest_report.get("time") or {}).items()}
    per_col = {c: n for c, n in per_col.items() if n}
    if per_col:  # columns of one table share their timestamps: the largest count, not the sum
        names = ", ".join(list(per_col)[:4]) + (" ..." if len(per_col) > 4 else "")
        out.append(f"input damaged: up to {max(per_col.values())} sample(s) per signal with a bad "
                   f"timestamp dropped ({names})")
    cols = (ingest_report.get("mapping") or {}).get("columns") or []
    oob = {c["column"]: int(c.get("out_of_bounds", 0)) for c in cols if c.get("out_of_bounds")}
    if oob:
        out.append("input damaged: physically impossible samples dropped: "
                   + ", ".join(f"{k} {v}" for k, v in oob.items()))
    return out


def damage_summary(ingest_report: dict[str, Any]) -> dict[str, Any]:
    """What the report's headline and the fleet index show of a log's damage:
    ``damaged`` (any of :func:`input_damage`'s warnings), ``damage_count`` (records skipped as
    corrupt + the largest per-signal count of bad timestamps + impossible samples dropped),
    ``truncated`` (reading stopped early) and ``damage`` (the warnings themselves)."""
    warnings = input_damage(ingest_report or {})
    dec = (ingest_report or {}).get("decode") or {}
    n = sum(int(v) for k, v in (dec.get("skipped") or {}).items() if k not in NOT_DAMAGE and v)
    times = [int(r.get("outlier_times", 0)) + int(r.get("nonfinite_time", 0))
             for r in ((ingest_report or {}).get("time") or {}).values()]
    n += max(times, default=0)
    n += sum(int(c.get("out_of_bounds", 0) or 0)
             for c in ((ingest_report or {}).get("mapping") or {}).get("columns") or [])
    return {"damaged": bool(warnings), "damage_count": n, "truncated": bool(dec.get("stopped_early")),
            "damage": warnings}

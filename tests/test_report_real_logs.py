"""Reports of the real third-party logs in ../shared/real_logs: every log is either reported
or listed with its one-line error naming the file, and the reports carry the log's hash."""

from __future__ import annotations

from mares_logs.estimation.verdict import KINDS as VERDICTS
from mares_logs.report import file_sha256
from mares_logs.report.fleet import find_logs, write_fleet


def test_fleet_over_real_logs(real_logs, tmp_path):
    logs = find_logs(real_logs)
    assert len(logs) >= 8
    res = write_fleet(logs, tmp_path / "out", root=real_logs, jobs=2)
    assert [e.log for e in res.entries] == [str(p) for p in logs]
    ok = [e for e in res.entries if e.ok]
    assert len(ok) >= 3  # the ArduSub logs ingest
    for e in res.failed:
        assert "\n" not in e.error and e.error.startswith(e.log), e.error
        assert "internal error" not in e.error
    index = (tmp_path / "out" / "index.html").read_text()
    for e in res.entries:
        assert e.log.split("/")[-1] in index
    for e in ok:
        html = (tmp_path / "out" / e.report).read_text()
        assert file_sha256(e.log) in html
        assert e.summary["status"] in VERDICTS
        assert f"data-status='{e.summary['status']}'" in html
    # the damaged MCAP is named as damaged, not as a crash
    crlf = next(e for e in res.entries if e.log.endswith("keelson-crlf-corrupted.mcap"))
    assert not crlf.ok and "damage" in crlf.error

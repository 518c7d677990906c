"""A quick built-in study, from start to its files."""

from __future__ import annotations

from pathlib import Path

import pytest

from telar_client import Client, Finding, NotFoundError, Progress, ValidationError


def test_quick_builtin_study(client: Client, tmp_path: Path) -> None:
    study = client.start_study("forces-over-time", quick=True)
    assert study.id.startswith("st") and study.name == "forces-over-time"
    assert study.placement == "local" and study.cluster is None
    seen: list[Progress] = []
    study.wait(progress=seen.append, timeout=60)
    assert study.status == "done"
    assert seen and seen[-1].status == "done" and seen[-1].fraction == 1.0
    assert seen[-1].runs_done == seen[-1].runs_total >= 1
    assert study.id in [s.id for s in client.studies()]

    findings = study.findings()
    assert findings and all(isinstance(f, Finding) for f in findings)
    assert all(f.claim and f.measured and isinstance(f.holds, bool) for f in findings)

    files = study.files()
    assert {"report.md", "summary.json", "runs.csv"} <= set(files)
    assert files["report.md"] == f"/api/v1/studies/{study.id}/files/report.md"
    summary = study.summary()
    assert isinstance(summary, dict) and summary
    report = study.download("report.md", tmp_path)
    assert report.stat().st_size > 0
    png = study.download(next(n for n in files if n.endswith(".png")), tmp_path / "plot.png")
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"

    run = client.run(study.id)
    assert run.kind == "study" and run.status == "done" and run.name == "forces-over-time"

    study.delete()
    with pytest.raises(NotFoundError) as err:
        client.study(study.id)
    assert err.value.field == "id"


def test_a_cluster_placement_on_a_server_without_one_is_refused(client: Client) -> None:
    with pytest.raises(ValidationError) as err:
        client.start_study("forces-over-time", quick=True, placement="cluster", slices=2)
    assert err.value.field == "placement"
    assert "--cluster-image" in err.value.message
    with pytest.raises(ValidationError) as err:
        client.start_study("forces-over-time", quick=True, slices=2)
    assert err.value.field == "slices"

"""The one progress bar (experiments/progress.py), used by reproduce and l1track sweep."""

from __future__ import annotations

import pytest

from l1track.experiments.progress import ProgressBar


def test_disabled_bar_writes_nothing(capsys: pytest.CaptureFixture[str]) -> None:
    with ProgressBar(enabled=False, total=2, description="flights") as bar:
        bar.stage("Table II")
        bar.advance(1)
        bar.grow(3)
        bar.update(completed=5, total=5)
    assert capsys.readouterr() == ("", "")


def test_bar_draws_on_stderr_only(capsys: pytest.CaptureFixture[str]) -> None:
    with ProgressBar(
        enabled=True, total=None, description="sweep", unit="chunks", show_remaining=True
    ) as bar:
        bar.update(completed=2, total=4)
        bar.update(completed=4, total=4)
    out, err = capsys.readouterr()
    assert out == ""
    assert "sweep" in err and "4/4" in err and "chunks" in err


def test_bar_stage_advance_and_grow(capsys: pytest.CaptureFixture[str]) -> None:
    bar = ProgressBar(enabled=True, total=2, description="flights")
    bar.stage("speed envelope")
    bar.grow(3)
    bar.advance(5)
    bar.close()
    bar.close()  # closing twice is harmless
    err = capsys.readouterr().err
    assert "speed envelope" in err and "5/5" in err

"""Progress bars: drawn on a terminal, never in pipes or with --quiet."""

from __future__ import annotations

import io

from sea_multilink.progress import progress_bar


class _Terminal(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_no_bar_off_a_terminal_or_when_quiet(monkeypatch):
    monkeypatch.setattr("sys.stderr", io.StringIO())
    assert progress_bar(True, "x")[0] is None
    monkeypatch.setattr("sys.stderr", _Terminal())
    assert progress_bar(False, "x")[0] is None


def test_bar_on_a_terminal(monkeypatch):
    term = _Terminal()
    monkeypatch.setattr("sys.stderr", term)
    update, close = progress_bar(True, "simulate")
    assert update is not None
    update(500, 1000)
    update(1000, 1000)
    close()
    assert "simulate" in term.getvalue()  # drawn (tqdm rate-limits the later redraws)

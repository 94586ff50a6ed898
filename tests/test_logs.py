"""Progress lines are records of the ``hoisttwin`` logger: on stderr, none with --quiet."""

from __future__ import annotations

import logging

import hoisttwin as ht
from hoisttwin.cli import main
from hoisttwin.logs import LOGGER_NAME, progress_logger

RUN = ["run", "--case", "case1", "--duration", "1"]


def _base_state() -> tuple[list[logging.Handler], int]:
    base = logging.getLogger(LOGGER_NAME)
    return list(base.handlers), base.level


def test_cli_progress_is_on_stderr_as_before_and_leaves_logging_as_it_was(tmp_path, capsys):
    before = _base_state()
    assert main([*RUN, "--out", str(tmp_path / "r")]) == 0
    out, err = capsys.readouterr()
    lines = err.strip().splitlines()
    assert lines and all(line.startswith("[hoisttwin] analytic case1 (0 kg) t = ")
                         for line in lines), err
    assert "(100 %)" in lines[-1]
    assert "[hoisttwin]" not in out
    assert _base_state() == before


def test_quiet_silences_the_progress(tmp_path, capsys):
    assert main([*RUN, "--quiet", "--out", str(tmp_path / "r")]) == 0
    assert capsys.readouterr().err == ""


def test_progress_lines_are_records_of_the_hoisttwin_logger(tmp_path, caplog, capsys):
    with caplog.at_level(logging.INFO, logger=LOGGER_NAME):
        assert main([*RUN, "--out", str(tmp_path / "r")]) == 0
    names = {r.name for r in caplog.records if r.getMessage().startswith("[hoisttwin]")}
    assert names == {"hoisttwin.plant.sampling"}
    assert all(r.levelno == logging.INFO for r in caplog.records)


def test_api_progress_prints_to_stderr_without_any_logging_set_up(capsys):
    base = logging.getLogger(LOGGER_NAME)
    handlers, level = list(base.handlers), base.level
    try:
        for h in handlers:
            base.removeHandler(h)
        base.setLevel(logging.NOTSET)
        ht.simulate(ht.build_case(case="case1", duration_s=0.5), progress=True)
        assert "[hoisttwin] analytic case1" in capsys.readouterr().err
    finally:
        for h in list(base.handlers):
            base.removeHandler(h)
        for h in handlers:
            base.addHandler(h)
        base.setLevel(level)


def test_an_application_handler_takes_the_lines_instead(capsys):
    """With a handler of its own on 'hoisttwin', the package adds none (nothing on stderr)."""
    base = logging.getLogger(LOGGER_NAME)
    handlers, level = list(base.handlers), base.level
    seen: list[str] = []

    class Keep(logging.Handler):
        def emit(self, record: logging.LogRecord) -> None:
            seen.append(record.getMessage())

    mine = Keep()
    try:
        for h in handlers:
            base.removeHandler(h)
        base.addHandler(mine)
        base.setLevel(logging.INFO)
        progress_logger("hoisttwin.test").info("hello")
        assert base.handlers == [mine]
        assert seen == ["hello"] and capsys.readouterr().err == ""
    finally:
        base.removeHandler(mine)
        for h in handlers:
            base.addHandler(h)
        base.setLevel(level)

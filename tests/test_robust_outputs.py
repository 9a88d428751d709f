"""Outputs are written whole or not at all: generate's set, plots, CSV; the targets generate refuses.

The interruptions are deterministic: a hook raises, or sends the signal to this
process, at a chosen point of the write (never a timed signal).
"""

import errno
import os
import signal
import stat
from pathlib import Path

import pytest

import codegen.atomic
import codegen.generate
from codegen.atomic import TEMP_PREFIX, commit, write_text, write_with
from codegen.generate import check, generate, written_by_rbsteer
from design.errors import RbsteerError
from design.library import builtin
from rbsteer.cli import main

PK = builtin("paper-known")


def one_line_error(capsys) -> str:
    err = capsys.readouterr().err
    assert err.startswith("rbsteer: error: ") and err.count("\n") == 1, err
    assert "Traceback" not in err
    return err.removeprefix("rbsteer: error: ").rstrip("\n")


def snapshot(folder: Path) -> dict:
    """Every entry of ``folder``: name -> bytes (files) or None (anything else)."""
    return {p.name: (p.read_bytes() if p.is_file() and not p.is_symlink() else None) for p in folder.iterdir()}


@pytest.fixture(scope="module")
def fresh(tmp_path_factory) -> dict:
    """What generate writes for paper-known, for comparisons."""
    out = tmp_path_factory.mktemp("fresh")
    generate([PK], out)
    return snapshot(out)


@pytest.fixture
def old_set(tmp_path, fresh) -> tuple[Path, dict]:
    """A folder holding an older set of paper-known's files: rbsteer's, each one line different."""
    out = tmp_path / "out"
    out.mkdir()
    for name, data in fresh.items():
        (out / name).write_bytes(data + b"\n/* an older generation */\n")
    return out, snapshot(out)


def no_temporaries(folder: Path) -> bool:
    return not [p for p in folder.iterdir() if p.name.startswith(TEMP_PREFIX)]


class Interrupt:
    """A hook that acts on its n-th call: ``raise_`` raises an exception, ``signum`` sends a signal."""

    def __init__(self, n, raise_=None, signum=None):
        self.n, self.raise_, self.signum, self.calls = n, raise_, signum, 0

    def __call__(self, *args, **kw):
        self.calls += 1
        if self.calls == self.n:
            if self.signum:
                os.kill(os.getpid(), self.signum)
            if self.raise_:
                raise self.raise_


def test_interrupt_while_staging_leaves_the_old_set(old_set, monkeypatch):
    out, before = old_set
    real_render = codegen.generate.render
    hook = Interrupt(2, raise_=KeyboardInterrupt())  # Ctrl-C while the second template renders

    def render(*a):
        hook()
        return real_render(*a)

    monkeypatch.setattr(codegen.generate, "render", render)
    with pytest.raises(KeyboardInterrupt):
        generate([PK], out)
    assert snapshot(out) == before and no_temporaries(out)


def test_sigint_inside_the_renames_waits_until_the_set_is_new(old_set, fresh, monkeypatch):
    out, before = old_set
    monkeypatch.setattr(codegen.atomic, "_on_replace", Interrupt(3, signum=signal.SIGINT))
    with pytest.raises(KeyboardInterrupt):  # delivered, after the last rename
        generate([PK], out)
    assert snapshot(out) == fresh and no_temporaries(out)


def test_ctrl_c_inside_the_renames_through_the_command_line(old_set, fresh, monkeypatch, capsys):
    out, _ = old_set
    monkeypatch.setattr(codegen.atomic, "_on_replace", Interrupt(3, signum=signal.SIGINT))
    assert main(["generate", "--design", "paper-known", "--out", str(out)]) == 130
    assert capsys.readouterr().err == "rbsteer: interrupted\n"
    assert snapshot(out) == fresh and no_temporaries(out)


def test_sigterm_inside_the_renames(old_set, fresh, monkeypatch, capsys):
    out, _ = old_set
    monkeypatch.setattr(codegen.atomic, "_on_replace", Interrupt(5, signum=signal.SIGTERM))
    assert main(["generate", "--design", "paper-known", "--out", str(out)]) == 143
    assert capsys.readouterr().err == "rbsteer: terminated\n"
    assert snapshot(out) == fresh and no_temporaries(out)


@pytest.mark.parametrize("n", [1, 4, 6])
def test_an_error_inside_the_renames_puts_the_old_set_back(old_set, monkeypatch, n):
    out, before = old_set
    monkeypatch.setattr(codegen.atomic, "_on_replace", Interrupt(n, raise_=OSError(errno.ENOSPC, "No space left")))
    with pytest.raises(RbsteerError, match="No space left"):
        generate([PK], out)
    assert snapshot(out) == before and no_temporaries(out)


def test_an_error_inside_the_renames_of_a_new_folder_leaves_it_empty(tmp_path, monkeypatch):
    out = tmp_path / "new"
    monkeypatch.setattr(codegen.atomic, "_on_replace", Interrupt(2, raise_=OSError(errno.EIO, "I/O error")))
    with pytest.raises(RbsteerError, match="I/O error"):
        generate([PK], out)
    assert snapshot(out) == {}


def test_a_symlink_among_the_targets_is_refused_and_nothing_is_written(tmp_path, capsys):
    out, outside = tmp_path / "out", tmp_path / "outside.h"
    out.mkdir()
    outside.write_text("the user's own file\n")
    (out / "rbsteer_common.h").symlink_to(outside)  # the last target written: checked before the first
    assert main(["generate", "--design", "paper-known", "--out", str(out), "--force"]) == 2
    assert "is a symbolic link" in one_line_error(capsys)
    assert outside.read_text() == "the user's own file\n"
    assert sorted(snapshot(out)) == ["rbsteer_common.h"]


def test_a_folder_in_place_of_an_output_is_refused_before_any_write(tmp_path, capsys):
    out = tmp_path / "out"
    (out / "Makefile").mkdir(parents=True)
    assert main(["generate", "--design", "paper-known", "--out", str(out), "--force"]) == 2
    assert "Makefile is a folder" in one_line_error(capsys)
    assert snapshot(out) == {"Makefile": None}


@pytest.mark.parametrize("name", ["Makefile", "rbs_paper_known.c", "rbs_paper_known_casadi.h"])
def test_a_file_rbsteer_did_not_write_needs_force(tmp_path, capsys, fresh, name):
    out = tmp_path / "out"
    out.mkdir()
    (out / name).write_text("# the user's own\n")
    assert main(["generate", "--design", "paper-known", "--out", str(out)]) == 2
    message = one_line_error(capsys)
    assert f"{name} was not written by rbsteer" in message and "pass --force" in message
    assert snapshot(out) == {name: b"# the user's own\n"}
    assert main(["generate", "--design", "paper-known", "--out", str(out), "--force"]) == 0
    assert snapshot(out) == fresh


def test_every_file_generate_writes_is_recognised_as_rbsteers(fresh, tmp_path):
    for name, data in fresh.items():
        (tmp_path / name).write_bytes(data)
        assert written_by_rbsteer(tmp_path / name), name
    (tmp_path / "other.c").write_text("/* This file was automatically generated by CasADi 3.8.2. */\n")
    assert not written_by_rbsteer(tmp_path / "other.c")  # CasADi's, but not for rbsteer


def test_regenerating_over_rbsteers_own_files_needs_no_force(old_set, fresh):
    out, _ = old_set
    generate([PK], out)
    assert snapshot(out) == fresh


def test_outputs_get_the_umask_permissions(tmp_path):
    old = os.umask(0o027)
    try:
        generate([PK], tmp_path / "out")
    finally:
        os.umask(old)
    modes = {stat.S_IMODE((tmp_path / "out" / n).stat().st_mode) for n in os.listdir(tmp_path / "out")}
    assert modes == {0o640}


@pytest.mark.parametrize("argv", [["generate", "--out", ""], ["generate", "--check", "--out", ""],
                                  ["figures", "--out", ""]])
def test_an_empty_out_is_refused(argv, tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    assert main(argv) == 2
    assert "--out is empty" in one_line_error(capsys)
    assert list(tmp_path.iterdir()) == []


def test_check_writes_nothing_into_the_folder_it_checks(old_set):
    out, before = old_set
    res = check([PK], out)
    assert sorted(res.differ) == sorted(before) and snapshot(out) == before


def test_write_with_keeps_the_old_file_whatever_the_writer_does(tmp_path):
    target = tmp_path / "t.txt"
    target.write_text("old and whole")

    def half_then_interrupt(tmp):
        tmp.write_text("ne")
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        write_with(target, half_then_interrupt)
    assert target.read_text() == "old and whole" and no_temporaries(tmp_path)
    write_text(target, "new and whole")
    assert target.read_text() == "new and whole" and no_temporaries(tmp_path)


def test_write_with_a_name_too_long_is_one_rbsteer_error(tmp_path):
    with pytest.raises(RbsteerError, match="File name too long"):
        write_text(tmp_path / ("a" * 300 + ".txt"), "x")
    assert no_temporaries(tmp_path)


def test_commit_of_nothing_is_nothing(tmp_path):
    commit([])
    assert list(tmp_path.iterdir()) == []


def test_an_interrupted_plot_save_keeps_the_old_png(tmp_path, monkeypatch):
    from matplotlib.figure import Figure

    from rbsteer.plots import pyplot, save

    plt = pyplot()
    target = tmp_path / "fig.png"
    fig = plt.figure()
    fig.gca().plot([0, 1], [1, 0])
    save(fig, target)
    old = target.read_bytes()
    assert old.startswith(b"\x89PNG")

    def savefig(self, fname, **kw):  # as an interrupted savefig: 54 bytes, then Ctrl-C
        Path(fname).write_bytes(old[:54])
        raise KeyboardInterrupt

    monkeypatch.setattr(Figure, "savefig", savefig)
    fig = plt.figure()
    with pytest.raises(KeyboardInterrupt):
        save(fig, target)
    assert target.read_bytes() == old and no_temporaries(tmp_path)


def test_an_interrupted_figures_run_keeps_every_old_figure(tmp_path, monkeypatch):
    import rbsteer.figures as figures
    from rbsteer.plots import pyplot, save

    def draw(path):
        fig = pyplot().figure()
        fig.gca().plot([0, 1])
        save(fig, path)

    monkeypatch.setattr(figures, "FIGURES", {"a.png": draw, "b.png": draw})
    figures.write_figures(tmp_path)
    before = snapshot(tmp_path)
    def interrupted(self, fname, **kw):
        Path(fname).write_bytes(b"\x89PNG truncated")
        raise KeyboardInterrupt

    monkeypatch.setattr("matplotlib.figure.Figure.savefig", interrupted)
    with pytest.raises(KeyboardInterrupt):
        figures.write_figures(tmp_path)
    assert snapshot(tmp_path) == before


def test_an_interrupted_csv_keeps_the_old_file(tmp_path):
    import numpy as np

    from rbsteer.simulate import write_csv

    class Boom:
        def __float__(self):
            raise KeyboardInterrupt

    class Traj:
        def __init__(self, last):
            self.last = last

        def columns(self):
            return [("t [s]", [0.0, 1.0, self.last])]

    target = tmp_path / "run.csv"
    write_csv(Traj(2.0), target)
    old = target.read_text()
    assert old.splitlines() == ["t [s]", "0.0", "1.0", "2.0"]
    with pytest.raises(KeyboardInterrupt):
        write_csv(Traj(Boom()), target)
    assert target.read_text() == old and no_temporaries(tmp_path)
    assert np.isfinite(float(old.splitlines()[-1]))

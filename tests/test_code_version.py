"""Logs name their code: the version with the commit it was written by (psl_repro/provenance.py)."""

import subprocess

import pytest

from psl_repro import __version__
from psl_repro.provenance import code_version, describe

GIT = ["git", "-c", "user.name=t", "-c", "user.email=t@example.invalid", "-c", "commit.gpgsign=false"]


def _git(root, *args):
    return subprocess.run([*GIT, "-C", str(root), *args], check=True, capture_output=True, text=True).stdout.strip()


def test_two_commits_give_two_versions_and_a_dirty_tree_says_so(tmp_path):
    _git(tmp_path, "init", "-q")
    (tmp_path / "a.txt").write_text("one\n")
    _git(tmp_path, "add", "a.txt")
    _git(tmp_path, "commit", "-q", "-m", "one")
    first = describe(tmp_path)
    assert first == f"{__version__} commit {_git(tmp_path, 'rev-parse', 'HEAD')}"
    (tmp_path / "a.txt").write_text("two\n")
    assert describe(tmp_path) == first + " dirty"
    _git(tmp_path, "commit", "-q", "-am", "two")
    second = describe(tmp_path)
    assert second != first and second.endswith(_git(tmp_path, "rev-parse", "HEAD"))


def test_outside_a_work_tree_the_version_alone(tmp_path):
    assert describe(tmp_path) == __version__


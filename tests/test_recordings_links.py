"""A recordings folder never leads out of itself: a symbolic link or a non-regular file named
like a dive is no dive (not listed, not served, not salvaged or quarantined)."""

import os

import pytest

from gcs.recording.library import DiveLibrary, UnknownDive
from tests.recording_files import synthetic_dive


def test_a_link_named_like_a_dive_is_not_listed_served_or_quarantined(tmp_path):
    outside = tmp_path / "outside"
    outside.mkdir()
    secret = synthetic_dive(outside, 10)  # a real, complete dive somewhere else
    folder = tmp_path / "recordings"
    folder.mkdir()
    mine = synthetic_dive(folder, 10)
    rid = "20260101-000000-abcd" if mine.stem != "20260101-000000-abcd" else "20260101-000001-abcd"
    link = folder / f"{rid}.mcap"
    link.symlink_to(secret)
    fifo = folder / "20260101-000002-abcd.mcap"
    os.mkfifo(fifo)
    lib = DiveLibrary(folder)
    assert lib.recover_all() == []
    assert [d["id"] for d in lib.list()] == [mine.stem], "only the regular file is a dive"
    for other in (rid, fifo.stem):
        with pytest.raises(UnknownDive):
            lib.path(other)
    assert link.is_symlink() and os.readlink(link) == str(secret), "left where it was, not quarantined"
    assert lib.path(mine.stem) == mine

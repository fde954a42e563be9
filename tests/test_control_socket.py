"""The control socket is trusted only in a folder of this user's own, and only with a peer of this
user: another user who creates the folder first in a shared temporary directory, and listens
there with a hello that runs code when unpickled, gets nothing run and nothing read.

The other user is real: a child process that drops to ``nobody`` (the tests run as root, as CI
does; as another user they cannot change uid and the cross-user tests fail with that reason).
"""

import os
import pickle
import shutil
import socket
import stat
import subprocess
import sys
import tempfile
import textwrap
from pathlib import Path

import pytest

from gcs.offline.bench.launch import ROOT, free_port
from gcs.shared import channel as chan

NOBODY = 65534


@pytest.fixture
def open_tmp():
    """A folder every user can reach (pytest's own temporary folders are root's only)."""
    path = Path(tempfile.mkdtemp(prefix="gcs-socket-test-", dir="/tmp"))
    path.chmod(0o755)
    yield path
    shutil.rmtree(path, ignore_errors=True)


def as_nobody(code: str, *, cwd: Path) -> subprocess.Popen:
    """Run ``code`` in a Python child that first becomes uid/gid ``nobody`` (what it needs is
    imported before: the interpreter's own files may not be readable by nobody)."""
    prelude = f"import os, socket, sys\nos.setgid({NOBODY})\nos.setuid({NOBODY})\n"
    return subprocess.Popen([sys.executable, "-c", prelude + textwrap.dedent(code)], cwd=cwd,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def test_a_folder_of_another_user_a_link_or_an_open_mode_is_refused_naming_it(tmp_path):
    if os.getuid() != 0:
        pytest.fail("these tests need root, to make a folder of another user (CI runs as root)")
    theirs = tmp_path / "theirs"
    theirs.mkdir(mode=0o700)
    os.chown(theirs, NOBODY, NOBODY)
    with pytest.raises(chan.Untrusted, match=rf"owned by uid {NOBODY}, not by this user \(uid 0\)"):
        chan.private_dir(theirs)
    open_ = tmp_path / "open"
    open_.mkdir()
    open_.chmod(0o755)
    with pytest.raises(chan.Untrusted, match="has mode 0755; required: 0700"):
        chan.private_dir(open_)
    link = tmp_path / "link"
    link.symlink_to(tmp_path / "mine")
    (tmp_path / "mine").mkdir(mode=0o700)
    with pytest.raises(chan.Untrusted, match="is a symbolic link"):
        chan.private_dir(link)
    fresh = chan.private_dir(tmp_path / "fresh")
    assert stat.S_IMODE(os.lstat(fresh).st_mode) == 0o700 and os.lstat(fresh).st_uid == 0


def test_a_peer_of_another_user_is_refused_before_anything_is_read(open_tmp):
    tmp_path = open_tmp
    shared = tmp_path / "shared"
    shared.mkdir()
    shared.chmod(0o777)
    path = shared / "s.sock"
    srv = socket.socket(socket.AF_UNIX, socket.SOCK_SEQPACKET)
    srv.bind(str(path))
    path.chmod(0o777)
    srv.listen(1)
    child = as_nobody(f"""
        import socket
        c = socket.socket(socket.AF_UNIX, socket.SOCK_SEQPACKET)
        c.connect({str(path)!r})
        c.send(b"not a pickle anyone should read")
        c.recv(1)
    """, cwd=tmp_path)
    try:
        srv.settimeout(10)
        peer, _ = srv.accept()
        assert chan.peer_uid(peer) == NOBODY
        with pytest.raises(chan.Untrusted, match=rf"runs as uid {NOBODY}, not as this user"):
            chan.check_peer(peer)
        peer.close()
    finally:
        srv.close()
        child.kill()
        child.wait()


def test_gcs_run_refuses_a_socket_folder_another_user_made_and_runs_none_of_its_code(open_tmp):
    """The attack as found: with XDG_RUNTIME_DIR unset, the socket's folder is in the shared
    temporary directory; another user creates it first and listens there with a hello whose
    unpickling would write a file. Before, `gcs run` as root unpickled it."""
    tmp_path = open_tmp
    shared = tmp_path / "tmp"
    shared.mkdir()
    shared.chmod(0o1777)  # as /tmp
    port = free_port()
    folder = shared / f"l2rov-gcs-{os.getuid()}"
    marker = shared / "ran-as-root"
    payload = pickle.dumps(("hello", _Marker(str(marker))))
    evil = as_nobody(f"""
        import os, socket, sys
        os.mkdir({str(folder)!r}, 0o777)
        os.chmod({str(folder)!r}, 0o777)
        s = socket.socket(socket.AF_UNIX, socket.SOCK_SEQPACKET)
        s.bind({str(folder / f'control-{port}.sock')!r})
        os.chmod({str(folder / f'control-{port}.sock')!r}, 0o777)
        s.listen(1)
        print("listening", flush=True)
        s.settimeout(60)
        try:
            c, _ = s.accept()
            c.send({payload!r})
            c.recv(1)
        except OSError:
            pass
    """, cwd=tmp_path)
    try:
        assert evil.stdout.readline().strip() == "listening", evil.stderr.read()
        env = {k: v for k, v in os.environ.items() if k != "XDG_RUNTIME_DIR"}
        env["TMPDIR"] = str(shared)
        p = subprocess.run([sys.executable, "-m", "gcs.cli", "run", "--no-view", "--port", str(port)],
                           cwd=ROOT, env=env, capture_output=True, text=True, timeout=60)
        assert p.returncode == 2, (p.returncode, p.stderr)
        assert f"control socket folder {folder}" in p.stderr and f"owned by uid {NOBODY}" in p.stderr, p.stderr
        assert not marker.exists(), "the other user's hello was unpickled"
    finally:
        evil.kill()
        evil.wait()


class _Marker:
    """Unpickling this writes a file: what a hostile hello could do instead."""

    def __init__(self, path: str):
        self.path = path

    def __reduce__(self):
        return (Path(self.path).write_text, ("unpickled",))

"""pkg_common.safe_files: a write stays inside its folder and never goes through a symbolic
link; the domain lock's folder is private and its lock file never followed. Every file outside
the folder is checked unchanged by its hash."""

import hashlib
import os
import stat

import pytest

from pkg_common import domains, safe_files


def digest(path) -> str:
    return hashlib.sha256(open(path, "rb").read()).hexdigest()


@pytest.fixture
def outside(tmp_path):
    victim = tmp_path / "victim.txt"
    victim.write_text("precious\n")
    return victim


def test_a_file_inside_is_written_and_its_folders_made(tmp_path):
    folder = tmp_path / "run"
    path = safe_files.write_text(folder, folder / "logs" / "a.json", "{}\n")
    assert path.read_text() == "{}\n" and (folder / "logs").is_dir()


@pytest.mark.parametrize("planted", ["file", "folder"])
def test_a_link_where_a_file_or_folder_should_be_is_refused(tmp_path, outside, planted):
    folder = tmp_path / "run"
    folder.mkdir()
    before = digest(outside)
    if planted == "file":
        (folder / "metadata.yaml").symlink_to(outside)
        target = folder / "metadata.yaml"
    else:
        (folder / "logs").symlink_to(tmp_path)
        target = folder / "logs" / "victim.txt"
    with pytest.raises(safe_files.LinkRefused, match="is a symbolic link; refusing"):
        safe_files.write_text(folder, target, "overwritten\n")
    assert digest(outside) == before


@pytest.mark.parametrize("path", ["../victim.txt", "/etc/victim.txt"])
def test_a_path_out_of_the_folder_is_refused(tmp_path, outside, path):
    folder = tmp_path / "run"
    folder.mkdir()
    before = digest(outside)
    target = folder / path if not path.startswith("/") else path
    with pytest.raises(safe_files.LinkRefused, match="is outside"):
        safe_files.write_text(folder, target, "overwritten\n")
    assert digest(outside) == before


def test_replace_puts_a_file_in_place_of_a_link_and_leaves_its_target(tmp_path, outside):
    folder = tmp_path / "run"
    folder.mkdir()
    before = digest(outside)
    (folder / "report.gif").symlink_to(outside)
    safe_files.write_text(folder, folder / ".tmp.gif", "new")
    safe_files.replace(folder, folder / ".tmp.gif", folder / "report.gif")
    assert not (folder / "report.gif").is_symlink()
    assert (folder / "report.gif").read_text() == "new" and digest(outside) == before


def test_the_lock_folder_is_made_private(tmp_path):
    lock_dir = tmp_path / "locks"
    domains.DomainLock(3, lock_dir).release()
    st = os.lstat(lock_dir)
    assert stat.S_IMODE(st.st_mode) == 0o700 and st.st_uid == os.geteuid()


def test_a_planted_lock_link_is_refused_and_its_target_untouched(tmp_path, outside):
    lock_dir = tmp_path / "locks"
    lock_dir.mkdir(mode=0o700)
    (lock_dir / "5.lock").symlink_to(outside)
    before = digest(outside)
    with pytest.raises(domains.LockDirRefused, match="5.lock is a symbolic link"):
        domains.DomainLock(5, lock_dir)
    assert digest(outside) == before


def test_a_lock_folder_that_is_a_link_or_someone_elses_is_refused(tmp_path):
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir(mode=0o700)
    (tmp_path / "linked").symlink_to(elsewhere)
    with pytest.raises(domains.LockDirRefused, match="is not a folder"):
        domains.DomainLock(6, tmp_path / "linked")
    assert list(elsewhere.iterdir()) == []
    if os.geteuid() != 0:
        pytest.skip("chown to another user needs root")  # this lab runs as root here
    theirs = tmp_path / "theirs"
    theirs.mkdir(mode=0o700)
    os.chown(theirs, 65534, 65534)
    with pytest.raises(domains.LockDirRefused, match="belongs to uid 65534"):
        domains.DomainLock(6, theirs)
    assert list(theirs.iterdir()) == []


def test_an_older_labs_open_lock_folder_is_closed(tmp_path):
    lock_dir = tmp_path / "locks"
    lock_dir.mkdir(mode=0o755)
    os.chmod(lock_dir, 0o777)
    domains.DomainLock(7, lock_dir).release()
    assert stat.S_IMODE(os.lstat(lock_dir).st_mode) == 0o700


@pytest.mark.parametrize("interpreter", ["/usr/bin/python3", "/tmp/a-long-folder-as-users-have"
                                         "/check/and/deeper/still/.venv/bin/python3.11"])
def test_a_participant_is_named_whatever_its_interpreters_path(interpreter):
    named = domains.describe_participants({
        41: f"{interpreter} -m pkg_controllers.controller_node --ros-args -r __node:=intruder",
        42: f"{interpreter} -m pkg_plant.plant_node --ros-args -p duration:=1.0"})
    assert "pid 41 (node intruder:" in named and "pid 42 (pkg_plant.plant_node:" in named

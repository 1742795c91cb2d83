"""Writing only inside the folder given, never through a symbolic link. No rclpy.

Everything the lab writes (bags, ``metadata.yaml``, status and provenance files, exports, the
analysis) goes through here: the path must lie inside ``folder`` (no ``..``), no component
between ``folder`` and the file may be a symbolic link, and the file itself is opened with
``O_NOFOLLOW``, so a link planted where a file should be is refused, never written through
(``/tmp`` and shared folders need not protect links: ``protected_symlinks=0`` here). The
folder the user named is theirs to choose; a link inside it is data, not an instruction.
"""

from __future__ import annotations

import errno
import os
import stat
from pathlib import Path


class LinkRefused(OSError):
    """A write that would go through a symbolic link or out of its folder."""

    def __init__(self, message: str):
        super().__init__(errno.ELOOP, message)
        self.message = message

    def __str__(self) -> str:
        return self.message


def _check_dirs(folder: Path, relative: Path, create: bool) -> None:
    """Every directory from ``folder`` down to the file's own is a real one (made when
    ``create``)."""
    current = folder
    for part in relative.parts[:-1]:
        current = current / part
        try:
            mode = os.lstat(current).st_mode
        except FileNotFoundError:
            if not create:
                return
            os.mkdir(current)
            continue
        if stat.S_ISLNK(mode):
            raise LinkRefused(f"{current} is a symbolic link; refusing to write through it")
        if not stat.S_ISDIR(mode):
            raise NotADirectoryError(errno.ENOTDIR, f"{current} is not a folder")


def target(folder, path, create_dirs: bool = True) -> Path:
    """``path`` (as any path: absolute, or from the working folder) checked for a write
    inside ``folder``, its folders made when asked."""
    folder = Path(os.path.abspath(folder))
    full = Path(os.path.abspath(path))
    try:
        relative = full.relative_to(folder)
    except ValueError:
        raise LinkRefused(f"{path} is outside {folder}; refusing to write there") from None
    if not relative.parts:
        raise IsADirectoryError(errno.EISDIR, f"{path} is the folder itself")
    if create_dirs:
        os.makedirs(folder, exist_ok=True)  # the folder given (the user's to name)
    _check_dirs(folder, relative, create_dirs)
    return full


def open_write(folder, path, binary: bool = False, exclusive: bool = False,
               append: bool = False, **kwargs):
    """``path`` (inside ``folder``) opened for writing, truncated (or new with
    ``exclusive``, or added to with ``append``); a link there is refused."""
    where = target(folder, path)
    flags = os.O_WRONLY | os.O_CREAT | os.O_NOFOLLOW | os.O_CLOEXEC
    flags |= os.O_EXCL if exclusive else os.O_APPEND if append else os.O_TRUNC
    try:
        fd = os.open(where, flags, 0o644)
    except OSError as err:
        if err.errno == errno.ELOOP:
            raise LinkRefused(f"{where} is a symbolic link; refusing to write through "
                              "it") from None
        raise
    if not stat.S_ISREG(os.fstat(fd).st_mode):
        os.close(fd)
        raise LinkRefused(f"{where} is not a regular file; refusing to write to it")
    return os.fdopen(fd, ("ab" if binary else "a") if append else "wb" if binary else "w",
                     **kwargs)


def write_text(folder, path, text: str) -> Path:
    with open_write(folder, path) as handle:
        handle.write(text)
    return target(folder, path, create_dirs=False)


def make_dirs(folder, path=".") -> Path:
    """``folder/path`` and its parents, none of them through a link."""
    return target(folder, Path(folder) / path / "_", create_dirs=True).parent


def replace(folder, temporary, path) -> None:
    """``os.replace`` of a file written beside ``path``: a link at ``path`` is replaced by
    the file, never written through."""
    os.replace(target(folder, temporary, False), target(folder, path, False))


def save_figure(fig, path, **kwargs) -> Path:
    """``fig.savefig`` into ``path`` (opened here: a link there is refused)."""
    path = Path(path)
    with open_write(path.parent, path, binary=True) as handle:
        fig.savefig(handle, format=path.suffix.lstrip(".") or "png", **kwargs)
    return path


def private_dir(path, what: str) -> Path:
    """``path``, made private (0700, ours) if missing, for ``what`` (e.g. 'the domain
    locks'); a path there that is a link, not a folder, or someone else's is refused (any user
    can create it in /tmp first, and plant links in it). Ours and open (an older lab's): closed
    again."""
    path = Path(path)
    try:
        os.mkdir(path, 0o700)
    except FileExistsError:
        pass
    st = os.lstat(path)
    if stat.S_ISLNK(st.st_mode) or not stat.S_ISDIR(st.st_mode):
        raise LinkRefused(f"{path} is not a folder (a link or a file); refusing to use it for "
                          f"{what}: remove it")
    if st.st_uid != os.geteuid():
        raise LinkRefused(f"{path} belongs to uid {st.st_uid}, not to us (uid "
                          f"{os.geteuid()}); refusing to use it for {what}: remove it")
    if st.st_mode & 0o077:
        os.chmod(path, 0o700)
    return path


def replace_text(folder, path, text: str) -> Path:
    """``text`` written to a new file of a random name in ``folder``, then moved onto
    ``path``: a reader never sees half of it, and a link at ``path`` is replaced."""
    import tempfile

    fd, temporary = tempfile.mkstemp(dir=folder, prefix=".tmp-")
    umask = os.umask(0)
    os.umask(umask)
    os.fchmod(fd, 0o644 & ~umask)  # as open_write makes files, not mkstemp's 0600
    with os.fdopen(fd, "w") as handle:
        handle.write(text)
    os.replace(temporary, target(folder, path, False))
    return Path(path)

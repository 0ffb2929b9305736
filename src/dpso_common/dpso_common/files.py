"""Crash-safe files: a write is complete or absent, never half there (temp file in the same
directory, fsync, os.replace, fsync of the directory). No ROS."""
import json
import os
import tempfile


def fsync_dir(directory):
    try:
        fd = os.open(directory, os.O_RDONLY)
    except OSError:
        return  # e.g. platforms without directory fds
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def write_text_atomic(path, text, keep_prev_if=None):
    """Crash-safe write of `text` to `path`. keep_prev_if: a callable(path) -> bool; when it
    says the current file is good, that file becomes <path>.prev first (a bad file never
    overwrites a good .prev)."""
    path = os.fspath(path)
    directory = os.path.dirname(os.path.abspath(path))
    fd, tmp = tempfile.mkstemp(dir=directory, prefix=os.path.basename(path) + '.', suffix='.tmp')
    try:
        with os.fdopen(fd, 'w', encoding='utf-8') as f:
            f.write(text)
            f.flush()
            os.fsync(f.fileno())
        os.chmod(tmp, 0o644)          # mkstemp makes 0600; these are files a person reads
        if keep_prev_if is not None and os.path.exists(path) and keep_prev_if(path):
            os.replace(path, path + '.prev')
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
    fsync_dir(directory)


def write_json_atomic(path, obj, indent=1, allow_nan=False):
    """Any JSON document, written the same crash-safe way."""
    write_text_atomic(path, json.dumps(obj, indent=indent, allow_nan=allow_nan))

"""Crash-safe save/restore of learner state.

File: JSON (indent=1) {"format": "dpso-state/1", "sha256": ..., "payload": ...};
sha256 is over the canonical payload (sorted keys, compact separators), so
truncation or corruption is detected. Writes are atomic (temp file in the same
directory, fsync, os.replace, fsync of the directory); the previous file is kept
as <path>.prev, but only if it still verifies (a bad file never overwrites a good .prev).
"""
import hashlib
import json
import os
import tempfile

FORMAT = 'dpso-state/1'


class CorruptStateError(Exception):
    """The state file is unreadable, truncated, of another format or fails its checksum."""


def _digest(payload):
    canon = json.dumps(payload, sort_keys=True, separators=(',', ':'))
    return hashlib.sha256(canon.encode('utf-8')).hexdigest()


def _fsync_dir(directory):
    try:
        fd = os.open(directory, os.O_RDONLY)
    except OSError:
        return  # e.g. platforms without directory fds
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def save_state(path, learner_dict):
    path = os.fspath(path)
    directory = os.path.dirname(os.path.abspath(path))
    doc = {'format': FORMAT, 'sha256': _digest(learner_dict), 'payload': learner_dict}
    text = json.dumps(doc, indent=1)
    fd, tmp = tempfile.mkstemp(dir=directory, prefix=os.path.basename(path) + '.', suffix='.tmp')
    try:
        with os.fdopen(fd, 'w', encoding='utf-8') as f:
            f.write(text)
            f.flush()
            os.fsync(f.fileno())
        if os.path.exists(path):
            try:
                load_state(path)
                os.replace(path, path + '.prev')
            except CorruptStateError:
                pass  # keep the older good .prev
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
    _fsync_dir(directory)


def load_state(path):
    """Payload of a verified state file; CorruptStateError if invalid, FileNotFoundError if absent."""
    with open(path, 'rb') as f:
        raw = f.read()
    try:
        doc = json.loads(raw.decode('utf-8'))
    except (UnicodeDecodeError, json.JSONDecodeError) as e:
        raise CorruptStateError(f'{path}: not valid JSON ({e})') from None
    if not isinstance(doc, dict) or doc.get('format') != FORMAT:
        raise CorruptStateError(f'{path}: format is not {FORMAT}')
    if 'payload' not in doc or doc.get('sha256') != _digest(doc['payload']):
        raise CorruptStateError(f'{path}: checksum mismatch')
    return doc['payload']


def load_latest_good(path):
    """(payload or None, problems): tries path, then path.prev."""
    problems = []
    for p in (os.fspath(path), os.fspath(path) + '.prev'):
        try:
            return load_state(p), problems
        except FileNotFoundError:
            problems.append(f'{p}: missing')
        except (CorruptStateError, OSError) as e:
            problems.append(str(e))
    return None, problems

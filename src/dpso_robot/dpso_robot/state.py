"""Crash-safe save/restore of learner state.

File: JSON {"format": "dpso-state/1", "sha256": ..., "payload": ...}, a key a line, the payload
in its canonical form (sorted keys, compact separators), which sha256 covers, so truncation or
corruption is detected. NaN and infinities are refused on save (ValueError) and on load
(CorruptStateError): a checkpoint never holds them. Writes are atomic (temp file in the same
directory, fsync, os.replace, fsync of the directory); the previous file is kept as <path>.prev,
but only if it still verifies (a bad file never overwrites a good .prev).

A save is two parts: snapshot() (the canonical text: cheap, on the caller's thread, and a copy
that later changes to the payload do not reach) and save_snapshot() (checksum, file, fsyncs:
the costly part, which a node runs on its background writer).
"""
import hashlib
import json
import os

from dpso_common.files import write_text_atomic

FORMAT = 'dpso-state/1'


class CorruptStateError(Exception):
    """The state file is unreadable, truncated, of another format or fails its checksum."""


def snapshot(payload):
    """The payload's canonical JSON text; ValueError for a NaN or infinity (never saved)."""
    return json.dumps(payload, sort_keys=True, separators=(',', ':'), allow_nan=False)


def _digest(payload):
    return _sha256(snapshot(payload))


def _sha256(canon):
    return hashlib.sha256(canon.encode('utf-8')).hexdigest()


def _verifies(path):
    try:
        load_state(path)
        return True
    except CorruptStateError:
        return False


def save_snapshot(path, canon):
    """Write a snapshot() as the state file at path."""
    text = (f'{{"format": {json.dumps(FORMAT)},\n "sha256": "{_sha256(canon)}",\n'
            f' "payload": {canon}}}\n')
    write_text_atomic(path, text, keep_prev_if=_verifies)


def save_state(path, learner_dict):
    save_snapshot(path, snapshot(learner_dict))


def _no_constant(name):
    raise ValueError(f'{name} is not allowed in a state file')


def load_state(path):
    """Payload of a verified state file; CorruptStateError if invalid (NaN or infinity
    included), FileNotFoundError if absent."""
    with open(path, 'rb') as f:
        raw = f.read()
    try:
        doc = json.loads(raw.decode('utf-8'), parse_constant=_no_constant)
    except (UnicodeDecodeError, ValueError) as e:   # JSONDecodeError is a ValueError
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

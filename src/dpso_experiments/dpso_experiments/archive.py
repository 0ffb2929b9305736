"""What a report is made from, in a committable form.

    OUT/archive/<condition>.jsonl.gz   every run of the report, one JSON line per run (seed order;
                                       the run file's dict less its per-evaluation scores, keys
                                       sorted), gzip without time stamp, so the same runs give
                                       the same bytes
    OUT/manifest.json                  the campaign: each command that ran runs, the code commit,
                                       wall time (the campaign's total over resumed invocations),
                                       the options, and per archived run its seed and the sha256
                                       of its line

OUT/runs/ (one file per run, not committed) is the working copy; with it absent the archive is
read instead (a run line whose sha256 disagrees with the manifest is an error). The report reads
no single evaluation, and they are 85 % of a run's bytes (10 MB a condition at 100 robots), so
the archive leaves them out: a run restored from it has no 'evaluations'."""
import gzip
import hashlib
import io
import json
import os
import subprocess

from dpso_common.files import write_json_atomic

ARCHIVE = 'archive'
MANIFEST = 'manifest.json'
FORMAT = 'dpso-runs-jsonl-gz/2'      # /1 kept the evaluations (still read)
NOT_ARCHIVED = ('evaluations',)


def archived(run):
    """What the archive keeps of a run."""
    return {k: v for k, v in run.items() if k not in NOT_ARCHIVED}


def run_line(run):
    return json.dumps(archived(run), sort_keys=True, separators=(',', ':'),
                      allow_nan=True).encode()


def archive_path(out, condition):
    return os.path.join(out, ARCHIVE, f'{condition}.jsonl.gz')


def _write_bytes_atomic(path, data):
    os.makedirs(os.path.dirname(path), exist_ok=True)
    try:
        with open(path, 'rb') as f:
            if f.read() == data:
                return
    except OSError:
        pass
    tmp = path + '.tmp'
    with open(tmp, 'wb') as f:
        f.write(data)
    os.replace(tmp, path)


def write_archive(out, runs):
    """Archive {condition: [run dicts]}; returns {condition: {seed (str): sha256 of its line}}."""
    listing = {}
    for c, rs in sorted(runs.items()):
        buf = io.BytesIO()
        entries = {}
        with gzip.GzipFile(filename='', mode='wb', fileobj=buf, mtime=0, compresslevel=9) as gz:
            for r in sorted(rs, key=lambda r: r['config']['seed']):
                line = run_line(r)
                gz.write(line + b'\n')
                entries[str(r['config']['seed'])] = hashlib.sha256(line).hexdigest()
        _write_bytes_atomic(archive_path(out, c), buf.getvalue())
        listing[c] = entries
    return listing


def read_archive(out, conditions, manifest=None):
    """{condition: {seed: run}} of the archived runs (missing files: no runs). A run whose line
    disagrees with the manifest's sha256 raises ValueError."""
    known = {}
    for c, entries in ((manifest or {}).get('archive', {}).get('conditions', {})).items():
        known[c] = {int(s): h for s, h in entries.items()}
    got = {}
    for c in conditions:
        got[c] = {}
        try:
            f = gzip.open(archive_path(out, c), 'rb')
        except OSError:
            continue
        with f:
            for k, line in enumerate(f):
                line = line.rstrip(b'\n')
                r = json.loads(line)
                seed = r['config']['seed']
                want = known.get(c, {}).get(seed)
                if want is not None and hashlib.sha256(line).hexdigest() != want:
                    raise ValueError(f'{archive_path(out, c)} line {k + 1} (seed {seed}): sha256 '
                                     f'differs from {os.path.join(out, MANIFEST)}')
                got[c][seed] = r
    return got


def load_manifest(out):
    try:
        with open(os.path.join(out, MANIFEST)) as f:
            return json.load(f)
    except (OSError, ValueError):
        return None


def save_manifest(out, manifest):
    write_json_atomic(os.path.join(out, MANIFEST), manifest, indent=1)


def code_version():
    """(commit, dirty) of the checkout holding this code; (None, None) without git."""
    here = os.path.dirname(os.path.abspath(__file__))
    try:
        commit = subprocess.run(['git', 'rev-parse', 'HEAD'], cwd=here, capture_output=True,
                                text=True, timeout=10, check=True).stdout.strip()
        top = subprocess.run(['git', 'rev-parse', '--show-toplevel'], cwd=here,
                             capture_output=True, text=True, timeout=10, check=True).stdout.strip()
        st = subprocess.run(['git', 'status', '--porcelain', '--untracked-files=no', '--',
                             'src', 'scripts'], cwd=top, capture_output=True, text=True,
                            timeout=10, check=True).stdout
    except (OSError, subprocess.SubprocessError):
        return None, None
    return commit, bool(st.strip())

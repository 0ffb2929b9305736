"""Reading what a run started as scripts/run starts it writes while it goes (for the ROS tests)."""
import json
import os
import time


def read_json(path):
    """The JSON document at path, or None while it is absent or half written."""
    try:
        with open(path) as f:
            return json.load(f)
    except (OSError, ValueError):
        return None


def wait_for(cond, timeout, what, alive=None):
    """cond()'s first true value within timeout s; AssertionError if alive (a Popen) ends first."""
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        v = cond()
        if v:
            return v
        if alive is not None and alive.poll() is not None:
            raise AssertionError(f'run ended while waiting for {what}')
        time.sleep(0.1)
    raise AssertionError(f'timed out waiting for {what}')


def counts(out, receiver):
    """Rejections per reason that a receiver (robot_<i>, arena_sim, ...) has written."""
    d = read_json(os.path.join(out, 'state', f'rejections_{receiver}.json'))
    return {} if d is None else d['rejected']

"""Hosts on one Linux machine: a network namespace per host, each with one veth link into a
bridge that lives in a namespace of its own (the access point), so nothing reaches the machine's
own namespace or interfaces. Links can be rate-limited (tbf: they queue and then drop, as WiFi
under load does) and cut and brought back. Needs root (CAP_NET_ADMIN, CAP_SYS_ADMIN) and
iproute2; pure Python otherwise (no ROS).

    with Network('t1', ['monitor', 'arena_sim', 'robot_0']) as net:
        net.limit('robot_0', rate_bit=200_000, burst=3000, queue=6000)
        subprocess.Popen(net.prefix('robot_0') + [...])
        net.cut('robot_0'); ...; net.restore('robot_0')
        net.stats('robot_0')   # per direction: bytes, packets, drops of its tbf
"""
import json
import os
import re
import shutil
import signal
import subprocess
import time

PREFIX = 'dpsonet'           # every namespace this module makes is named dpsonet<tag>_<host>
SWITCH = 'ap'                # the bridge's namespace: dpsonet<tag>_ap
SUBNET = '10.77.0.'          # host k is 10.77.0.<k + 10>/24 (the namespaces are isolated)


class NetnsError(RuntimeError):
    """A namespace, link or qdisc could not be made (the message says which command)."""


def _ip(*args, check=True):
    p = subprocess.run(list(args), capture_output=True, text=True)
    if check and p.returncode != 0:
        raise NetnsError(f'{" ".join(args)}: {p.stderr.strip() or p.returncode}')
    return p


def unavailable():
    """Why namespaces cannot be made here ('' if they can): no ip/tc, not root, or refused."""
    for tool in ('ip', 'tc'):
        if shutil.which(tool) is None:
            return f'no `{tool}` command (iproute2)'
    if os.geteuid() != 0:
        return 'not root: network namespaces need CAP_SYS_ADMIN and CAP_NET_ADMIN'
    probe = f'{PREFIX}probe{os.getpid()}'
    p = _ip('ip', 'netns', 'add', probe, check=False)
    if p.returncode != 0:
        return f'`ip netns add` refused: {p.stderr.strip()}'
    _ip('ip', 'netns', 'del', probe, check=False)
    return ''


def remove_stale():
    """Deletes the namespaces of earlier runs whose creating process is gone (tag = its pid)."""
    p = _ip('ip', 'netns', 'list', check=False)
    for line in p.stdout.splitlines():
        name = line.split()[0] if line.split() else ''
        if not name.startswith(PREFIX):
            continue
        pid = re.match(r'\d*', name[len(PREFIX):]).group()
        if pid and not os.path.exists(f'/proc/{pid}'):
            _ip('ip', 'netns', 'del', name, check=False)


class Network:
    """Hosts joined by one bridge. tag makes the names unique (default: this process's pid;
    a tag must start with the creating pid for remove_stale())."""

    def __init__(self, tag, hosts):
        self.tag = str(tag)
        self.hosts = list(hosts)
        if len(set(self.hosts)) != len(self.hosts) or not self.hosts:
            raise ValueError(f'hosts must be distinct and not empty: {self.hosts}')
        self.made = []          # namespaces created, for destroy()
        self.down = set()

    # --- names -----------------------------------------------------------------------
    def ns(self, host):
        return f'{PREFIX}{self.tag}_{host}'

    def address(self, host):
        return SUBNET + str(self.hosts.index(host) + 10)

    def port(self, host):
        """The bridge's port towards host (in the access point's namespace)."""
        return f'p{self.hosts.index(host)}'

    def prefix(self, host):
        """argv to put before a command so that it runs on host."""
        return ['ip', 'netns', 'exec', self.ns(host)]

    def prefix_template(self):
        """scripts/run's --prefix: each child on the host named like the child."""
        return f'ip netns exec {PREFIX}{self.tag}_{{name}}'

    # --- life ------------------------------------------------------------------------
    def create(self):
        try:
            ap = self.ns(SWITCH)
            self._add_ns(ap)
            _ip('ip', '-n', ap, 'link', 'add', 'br0', 'type', 'bridge')
            # flood multicast (DDS discovery) to every port: no IGMP querier on this bridge
            _ip('ip', '-n', ap, 'link', 'set', 'br0', 'type', 'bridge', 'mcast_snooping', '0')
            _ip('ip', '-n', ap, 'link', 'set', 'br0', 'up')
            for h in self.hosts:
                ns = self.ns(h)
                self._add_ns(ns)
                # both ends made inside their namespaces: no name ever exists in the root one
                _ip('ip', 'link', 'add', 'eth0', 'netns', ns, 'type', 'veth',
                    'peer', 'name', self.port(h), 'netns', ap)
                _ip('ip', '-n', ap, 'link', 'set', self.port(h), 'master', 'br0', 'up')
                _ip('ip', '-n', ns, 'link', 'set', 'lo', 'up')
                _ip('ip', '-n', ns, 'addr', 'add', self.address(h) + '/24', 'dev', 'eth0')
                _ip('ip', '-n', ns, 'link', 'set', 'eth0', 'multicast', 'on', 'up')
                _ip('ip', '-n', ns, 'route', 'add', '224.0.0.0/4', 'dev', 'eth0')
        except Exception:
            self.destroy()
            raise
        return self

    def _add_ns(self, ns):
        _ip('ip', 'netns', 'add', ns)
        self.made.append(ns)

    def pids(self):
        """Processes running in this network's namespaces (what was started on its hosts)."""
        out = []
        for ns in self.made:
            p = _ip('ip', 'netns', 'pids', ns, check=False)
            out += [int(x) for x in p.stdout.split() if x.isdigit()]
        return out

    def kill_all(self, grace=3.0):
        """SIGINT to every process on the network's hosts, SIGKILL to those left after grace s."""
        for sig, wait in ((signal.SIGINT, grace), (signal.SIGKILL, 2.0)):
            pids = self.pids()
            for pid in pids:
                try:
                    os.kill(pid, sig)
                except ProcessLookupError:
                    pass
            end = time.monotonic() + wait
            while pids and time.monotonic() < end:
                time.sleep(0.05)
                pids = self.pids()
            if not pids:
                return

    def destroy(self):
        """Deletes every namespace made (their veths and the bridge go with them). Processes
        still inside keep theirs alive: end them first."""
        errors = []
        for ns in reversed(self.made):
            p = _ip('ip', 'netns', 'del', ns, check=False)
            if p.returncode != 0:
                errors.append(f'{ns}: {p.stderr.strip()}')
        self.made = []
        if errors:
            raise NetnsError('could not delete ' + '; '.join(errors))

    def __enter__(self):
        return self.create()

    def __exit__(self, *exc):
        try:
            self.kill_all()
        finally:
            self.destroy()

    # --- links -----------------------------------------------------------------------
    def limit(self, host, rate_bit, burst, queue):
        """Both directions of host's link: tbf at rate_bit [bit/s], bucket burst [bytes],
        queue [bytes] (a packet that finds the queue full is dropped)."""
        args = ['root', 'tbf', 'rate', f'{int(rate_bit)}bit', 'burst', str(int(burst)),
                'limit', str(int(queue))]
        _ip('tc', '-n', self.ns(host), 'qdisc', 'replace', 'dev', 'eth0', *args)
        _ip('tc', '-n', self.ns(SWITCH), 'qdisc', 'replace', 'dev', self.port(host), *args)

    def cut(self, host):
        """host out of range: the access point's port goes down (the host sees no carrier)."""
        _ip('ip', '-n', self.ns(SWITCH), 'link', 'set', self.port(host), 'down')
        self.down.add(host)

    def restore(self, host):
        _ip('ip', '-n', self.ns(SWITCH), 'link', 'set', self.port(host), 'up')
        self.down.discard(host)

    def stats(self, host):
        """{'up': host -> bridge, 'down': bridge -> host}, each the tbf's counters: bytes,
        packets, drops, overlimits, backlog [bytes], and the link's own transmit counters
        (link_bytes, link_packets, link_dropped)."""
        return {'up': self._qdisc(self.ns(host), 'eth0'),
                'down': self._qdisc(self.ns(SWITCH), self.port(host))}

    def _qdisc(self, ns, dev):
        q = json.loads(_ip('tc', '-n', ns, '-s', '-j', 'qdisc', 'show', 'dev', dev).stdout)[0]
        link = json.loads(_ip('ip', '-n', ns, '-s', '-j', 'link', 'show', 'dev', dev).stdout)[0]
        tx = link.get('stats64', {}).get('tx', {})
        return dict(qdisc=q.get('kind'), bytes=q.get('bytes', 0), packets=q.get('packets', 0),
                    drops=q.get('drops', 0), overlimits=q.get('overlimits', 0),
                    backlog=q.get('backlog', 0), link_bytes=tx.get('bytes', 0),
                    link_packets=tx.get('packets', 0), link_dropped=tx.get('dropped', 0))

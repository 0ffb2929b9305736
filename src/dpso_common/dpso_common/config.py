"""One typed configuration: a Param per concept (name, type, default, unit, range or choices,
help, read_only) and a Spec, an ordered set of them. scripts/run's flags and YAML keys, every
node's parameters, the launch file's arguments and the engine's RunConfig come from these
(docs/ARCHITECTURE.md, "Configuration"). Pure Python: no ROS here (params.py is the ROS glue).

Coercion is strict where a mistake is likely: an integer is accepted for a float (YAML `4`
becomes 4.0), nothing else changes type (a string, a bool or 4.5 for an integer is an error)."""
import array
import math
import numbers
from dataclasses import dataclass, replace

from . import khepera, seeds


class ConfigError(ValueError):
    """A value that does not fit its spec; str() is one line that names the key."""


KINDS = {int: 'an integer', float: 'a number', bool: 'true or false', str: 'a string',
         list: 'a list of numbers'}


@dataclass(frozen=True)
class Param:
    name: str
    type: type                  # int, float, bool, str or list (of `item`s)
    default: object
    help: str
    unit: str = ''              # SI unit of the value ('' for counts, names and flags)
    lo: float = None            # inclusive range (as ROS checks it); None: unbounded
    hi: float = None
    choices: tuple = ()
    read_only: bool = True      # a live change makes no sense (set once, at start-up)
    item: type = float          # a list's elements: float or str

    def __post_init__(self):
        if self.type not in KINDS or self.item not in (float, str):
            raise TypeError(f'{self.name}: unsupported type {self.type!r}')
        self.coerce(self.default)           # a default that breaks its own spec is a bug

    @property
    def flag(self):
        return '--' + self.name.replace('_', '-')

    def but(self, **changes):
        """The same concept with another default or text (a caller's documented choice)."""
        return replace(self, **changes)

    def limits(self):
        """The range or the choices, as text ('' when unconstrained)."""
        if self.choices:
            return 'one of ' + ', '.join(map(repr, self.choices))
        num = str if self.type is int else '{:g}'.format
        if self.lo is not None and self.hi is not None:
            return f'{num(self.lo)} .. {num(self.hi)}'
        if self.lo is not None:
            return f'>= {num(self.lo)}'
        return f'<= {num(self.hi)}' if self.hi is not None else ''

    def describe(self):
        """Help text with unit, limits and default: argparse help and descriptions."""
        unit = f' [{self.unit}]' if self.unit else ''
        lim = self.limits()
        default = self.default if self.type is not list else f'{len(self.default)} values'
        return f'{self.help}{unit} ({lim + "; " if lim else ""}default {default!r})'

    def kind(self):
        return 'a list of strings' if self.type is list and self.item is str else KINDS[self.type]

    def coerce(self, value):
        """value converted to the declared type and checked; ConfigError if it does not fit."""
        t, bad = self.type, ConfigError(f'{self.name}: expected {self.kind()}, got {value!r}')
        if t is float:
            if isinstance(value, bool) or not isinstance(value, numbers.Real):
                raise bad
            value = float(value)
            if not math.isfinite(value):
                raise ConfigError(f'{self.name}: must be finite, got {value!r}')
        elif t is int:
            if isinstance(value, bool) or not isinstance(value, numbers.Integral):
                raise bad
            value = int(value)
        elif t is list:
            if isinstance(value, (str, bytes)) or not isinstance(value, (list, tuple,
                                                                         array.array)):
                raise bad
            if self.item is str:
                if not all(isinstance(x, str) for x in value):
                    raise bad
                return list(value)
            if not all(isinstance(x, numbers.Real) and not isinstance(x, bool) for x in value):
                raise bad
            value = [float(x) for x in value]
            if not all(math.isfinite(x) for x in value):
                raise ConfigError(f'{self.name}: every value must be finite')
            return value
        elif not isinstance(value, t):
            raise bad
        if self.choices and value not in self.choices:
            raise ConfigError(f'{self.name}: {value!r} is not {self.limits()}')
        if (self.lo is not None and value < self.lo) or (self.hi is not None and value > self.hi):
            raise ConfigError(f'{self.name}: {value!r} is out of range {self.limits()}')
        return value

    def parse(self, text):
        """A command-line string converted and checked (ConfigError if it does not fit)."""
        try:
            if self.type is int:
                value = int(text)
            elif self.type is float:
                value = float(text)
            elif self.type is bool:
                value = {'true': True, 'false': False}[text.strip().lower()]
            elif self.type is list:
                value = [self.item(x.strip()) for x in text.strip('[] ').split(',') if x.strip()]
            else:
                value = text
        except (ValueError, KeyError):
            raise ConfigError(f'{self.name}: expected {self.kind()}, got {text!r}') from None
        return self.coerce(value)


class Spec:
    """An ordered set of Params, one per name."""

    def __init__(self, *params):
        self.params = {}
        for p in params:
            if p.name in self.params:
                raise ValueError(f'{p.name} twice in one spec')
            self.params[p.name] = p

    def __iter__(self):
        return iter(self.params.values())

    def __getitem__(self, name):
        return self.params[name]

    def __contains__(self, name):
        return name in self.params

    def names(self):
        return list(self.params)

    def defaults(self):
        return {p.name: (list(p.default) if p.type is list else p.default) for p in self}

    def coerce(self, values, source='config'):
        """values (a mapping) checked key by key against the spec: unknown keys and values
        that do not fit are a ConfigError naming the source."""
        if not isinstance(values, dict):
            raise ConfigError(f'{source}: expected a mapping of keys to values')
        unknown = sorted(set(map(str, values)) - set(self.params))
        if unknown:
            raise ConfigError(f'{source}: unknown key(s) {", ".join(unknown)} '
                              f'(known: {", ".join(self.params)})')
        out = {}
        for k, v in values.items():
            try:
                out[k] = self.params[k].coerce(v)
            except ConfigError as e:
                raise ConfigError(f'{source}: {e}') from None
        return out


# --------------------------------------------------------- concepts shared by several nodes
ROBOTS = Param('robots', int, 10, 'robots in the team (namespaces robot_0 .. robot_<n-1>)',
               lo=1, hi=100)
SEED = Param('seed', int, 0, 'run seed; every random stream derives from it (seeds.py)',
             lo=0, hi=2**32 - 1)
FINAL_TEST = Param('final_test', str, '', "the final protocol's test whose streams to use "
                   "('alone' or 'team', seeds.final_test_seed); '' = the run seed's own",
                   choices=('',) + tuple(sorted(seeds.FINAL_TESTS)))
CONTROL_DT = Param('control_dt', float, khepera.CONTROL_DT, 'control step', 's',
                   lo=0.001, hi=1.0)
MAX_SPEED = Param('max_speed', float, khepera.MAX_WHEEL_SPEED, 'wheel speed cap', 'm/s',
                  lo=0.001, hi=10.0)
RELPOS_RATE = Param('relpos_rate', float, 15.0,
                    'measurement rounds of the relative-positioning board per s of sim time',
                    'Hz', lo=0.001, hi=1000.0)
OCCLUSION = Param('occlusion', bool, False, 'third robots block the relative-positioning line '
                  'of sight (off: the simulated conditions; on: the real board)')
# what drives a robot whose commands stopped: the driver adapter sends its driver a zero Twist,
# the realtime simulator drives it as stopped (the lockstep simulator waits: step_timeout)
CMD_TIMEOUT = Param('cmd_timeout', float, 0.5, 'no cmd_vel for this long (wall time): the robot '
                    'is driven as stopped', 's', lo=0.01, hi=60.0)
REJECTIONS_FILE = Param('rejections_file', str, '',
                        'JSON file of rejected input counts per reason ("" = none)')

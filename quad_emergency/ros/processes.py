"""Start, watch and stop node processes: a launcher and a test fixture without launch.

Every child runs in its own session (``start_new_session=True``, so its process group can be
signalled as a whole and a terminal's Ctrl-C reaches only the parent), with the group's
environment (``ROS_DOMAIN_ID``, ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST``,
``PYTHONUNBUFFERED=1``); its stdout and stderr lines appear on the parent's stdout prefixed
``[name] ``. :meth:`ProcessGroup.stop` sends SIGINT, then SIGTERM, then SIGKILL to each
group, so no child outlives the group.
"""

import collections
import json
import os
import signal
import subprocess
import sys
import threading
import time

#: Exit codes of a node stopped by SIGINT: clean exit, the shell's 128 + 2, killed by it.
SIGINT_EXIT_CODES = (0, 130, -signal.SIGINT)


def python_node_argv(module, node_name, params=None, params_file=None, ros_args=()):
    """Return ``[python, -m, module, --ros-args, -r, __node:=name, -p, k:=v, ...]``.

    Values are written as YAML (``True`` -> ``true``, lists ``[1.0, 2.0]``); ``params_file``
    adds ``--params-file``; ``ros_args`` are appended after ``--ros-args``.
    """
    argv = [sys.executable, '-m', module, '--ros-args', '-r', f'__node:={node_name}']
    if params_file is not None:
        argv += ['--params-file', os.fspath(params_file)]
    for key, value in (params or {}).items():
        argv += ['-p', f'{key}:={_yaml_value(value)}']
    return argv + list(ros_args)


def _yaml_value(value):
    if isinstance(value, bool):
        return 'true' if value else 'false'
    if isinstance(value, (list, tuple)):
        return '[' + ','.join(_yaml_value(v) for v in value) + ']'
    if isinstance(value, str):
        return json.dumps(value)           # quoted: '' and '4' stay strings in YAML
    return repr(value) if isinstance(value, float) else str(value)


class _Child:
    """One started process, its reader thread and its recent output lines."""

    def __init__(self, name, process, keep_lines, how):
        self.name = name
        self.process = process
        self.lines = collections.deque(maxlen=keep_lines)
        self.reader = None
        self.how = how                  # (argv, env, cwd), for ProcessGroup.restart
        self.starts = 1


class ProcessGroup:
    """Child processes started and stopped together (a context manager).

    Parameters
    ----------
    domain_id : int, optional
        ``ROS_DOMAIN_ID`` of every child (unset: inherited).
    env : dict, optional
        Base environment (default: this process's); the group's variables override it.
    localhost_only : bool
        Set ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST``.
    output : file, optional
        Where prefixed lines go (default: ``sys.stdout`` at the time of each line).
    keep_lines : int
        Output lines remembered per child (:meth:`output`, :meth:`wait_for_line`).
    """

    def __init__(self, domain_id=None, env=None, localhost_only=True, output=None,
                 keep_lines=1000):
        self.env = dict(os.environ if env is None else env)
        self.env['PYTHONUNBUFFERED'] = '1'
        if domain_id is not None:
            self.env['ROS_DOMAIN_ID'] = str(int(domain_id))
        if localhost_only:
            self.env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
        self._output = output
        self._keep_lines = keep_lines
        self._children = {}
        self.escalated = {}
        self._lock = threading.Lock()
        self._changed = threading.Condition(self._lock)

    # -- starting and watching -----------------------------------------------------------------

    def start(self, name, argv, env=None, cwd=None, first_argv=None):
        """Start ``argv`` as child ``name`` (unique); return its ``subprocess.Popen``.

        ``first_argv`` (optional) is this first start's command line only; a :meth:`restart`
        runs ``argv``.
        """
        if name in self._children:
            raise ValueError(f'a child called {name!r} exists already')
        child = _Child(name, None, self._keep_lines, (argv, env, cwd))
        return self._spawn(child, first_argv)

    def restart(self, name):
        """Start child ``name`` again with its first argv, env and cwd; return the Popen.

        The previous process must have exited (:meth:`poll` lists it); anything it left in its
        process group is killed first. Its remembered output lines are kept.

        Raises
        ------
        ValueError
            If ``name`` is unknown or its process is still running.
        """
        child = self._children.get(name)
        if child is None or child.process.poll() is None:
            raise ValueError(f'{name!r} is not a child that has exited')
        _signal_group(child.process.pid, signal.SIGKILL)
        child.reader.join(1.0)
        child.starts += 1
        return self._spawn(child)

    def starts(self, name):
        """Return how many times child ``name`` was started (1 + its restarts)."""
        return self._children[name].starts

    def _spawn(self, child, argv=None):
        how_argv, env, cwd = child.how
        argv = argv or how_argv
        child.process = subprocess.Popen(argv, env=dict(self.env, **(env or {})), cwd=cwd,
                                         stdin=subprocess.DEVNULL, stdout=subprocess.PIPE,
                                         stderr=subprocess.STDOUT, start_new_session=True)
        child.reader = threading.Thread(target=self._read, args=(child, child.process),
                                        daemon=True, name=f'output-{child.name}')
        self._children[child.name] = child
        child.reader.start()
        return child.process

    def _read(self, child, process):
        for raw in iter(process.stdout.readline, b''):
            line = raw.decode('utf-8', 'replace').rstrip('\n')
            with self._changed:
                child.lines.append(line)
                out = self._output or sys.stdout
                out.write(f'[{child.name}] {line}\n')
                out.flush()
                self._changed.notify_all()
        process.stdout.close()
        with self._changed:
            self._changed.notify_all()

    @property
    def names(self):
        """Return the children's names in start order."""
        return tuple(self._children)

    def pid(self, name):
        """Return the process id of child ``name``."""
        return self._children[name].process.pid

    def output(self, name):
        """Return the remembered output lines of child ``name``."""
        with self._lock:
            return list(self._children[name].lines)

    def poll(self):
        """Return ``[(name, exit code)]`` of the children that have exited."""
        return [(c.name, c.process.returncode) for c in self._children.values()
                if c.process.poll() is not None]

    def wait_for_line(self, name, predicate, timeout=10.0):
        """Return the first output line of ``name`` satisfying ``predicate`` (str or callable).

        Raises
        ------
        TimeoutError
            Naming the child and its last lines, if none matched within ``timeout`` [s] or
            the child's output ended first.
        """
        test = (lambda line: predicate in line) if isinstance(predicate, str) else predicate
        child = self._children[name]
        deadline = time.monotonic() + timeout
        with self._changed:
            while True:
                for line in child.lines:
                    if test(line):
                        return line
                left = deadline - time.monotonic()
                ended = child.process.stdout.closed
                if left <= 0 or ended:
                    tail = ' | '.join(list(child.lines)[-5:])
                    why = 'its output ended' if ended else f'{timeout} s passed'
                    raise TimeoutError(f'{name}: no matching output line before {why}; '
                                       f'last lines: {tail}')
                self._changed.wait(left)

    def wait(self, name, timeout=10.0):
        """Return the exit code of child ``name`` once it exits (TimeoutError naming it)."""
        try:
            code = self._children[name].process.wait(timeout)
        except subprocess.TimeoutExpired:
            raise TimeoutError(f'{name}: still running after {timeout} s') from None
        self._children[name].reader.join(timeout)
        return code

    # -- stopping ------------------------------------------------------------------------------

    def stop(self, timeout=10.0):
        """Stop every child: SIGINT, then SIGTERM, then SIGKILL, ``timeout`` [s] per stage.

        The SIGINT stage outlasts a node's own shutdown watchdog (``node.SHUTDOWN_WATCHDOG``,
        8 s), so a slow clean-up ends with the node's report, not a SIGTERM.

        Each signal goes to the child's whole process group; after the leader exits, the
        group gets a SIGKILL for anything it left behind. Returns ``{name: exit code}``;
        :attr:`escalated` names the children that needed more than SIGINT (``{name: the last
        signal sent}``).
        """
        if any(c.process.poll() is None for c in self._children.values()):
            self.escalated = {}               # (a second stop, with nothing left, keeps it)
        for stage in (signal.SIGINT, signal.SIGTERM, signal.SIGKILL):
            running = [c for c in self._children.values() if c.process.poll() is None]
            if not running:
                break
            for child in running:
                if stage != signal.SIGINT:
                    self.escalated[child.name] = stage.name
                _signal_group(child.process.pid, stage)
            deadline = time.monotonic() + timeout
            for child in running:
                try:
                    child.process.wait(max(deadline - time.monotonic(), 0.0))
                except subprocess.TimeoutExpired:
                    pass
        for child in self._children.values():
            _signal_group(child.process.pid, signal.SIGKILL)   # stragglers in the group
            child.process.wait()
            child.reader.join(timeout)
        return {c.name: c.process.returncode for c in self._children.values()}

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.stop()


def _signal_group(pgid, signum):
    """Send ``signum`` to process group ``pgid`` (its leader's pid); ignore a gone group."""
    try:
        os.killpg(pgid, signum)
    except (ProcessLookupError, PermissionError):
        pass


def install_signal_handlers(group, timeout=5.0):
    """Make SIGINT and SIGTERM stop ``group`` and exit (a launcher's main; no orphans).

    The children run in their own sessions, so a terminal's Ctrl-C reaches only the parent:
    the handler stops them (:meth:`ProcessGroup.stop`) and exits with ``128 + signal``.
    Returns the previous handlers ``{signum: handler}``.
    """
    def handler(signum, _frame):
        signal.signal(signum, signal.SIG_IGN)       # a second Ctrl-C does not cut cleanup
        group.stop(timeout)
        raise SystemExit(128 + signum)

    return {signum: signal.signal(signum, handler) for signum in (signal.SIGINT,
                                                                  signal.SIGTERM)}

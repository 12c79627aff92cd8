"""Timing and machine description for benchmarks (medians; the machine is noisy)."""

import datetime
import os
import platform
import statistics
import time


def median_time(fn, repeat=21, warmup=2):
    """Return (median, min, max) wall time of ``fn()`` in seconds over ``repeat`` calls."""
    for _ in range(warmup):
        fn()
    samples = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        samples.append(time.perf_counter() - t0)
    return statistics.median(samples), min(samples), max(samples)


def machine_description():
    """Return a one-line description of this machine (CPU model, cores, Python, numpy)."""
    import numpy
    import scipy
    cpu = platform.processor() or platform.machine()
    try:
        with open('/proc/cpuinfo', encoding='utf-8') as stream:
            for line in stream:
                if line.startswith('model name'):
                    cpu = line.split(':', 1)[1].strip()
                    break
    except OSError:
        pass
    return (f'{cpu}, {os.cpu_count()} cores, {platform.system()} {platform.release()}, '
            f'Python {platform.python_version()}, numpy {numpy.__version__}, '
            f'scipy {scipy.__version__}')


def stamp():
    """Return the UTC date and time of the run."""
    return datetime.datetime.now(datetime.timezone.utc).strftime('%Y-%m-%d %H:%M UTC')


def md_table(header, rows):
    """Return a Markdown table."""
    lines = ['| ' + ' | '.join(header) + ' |', '|' + '---|' * len(header)]
    lines += ['| ' + ' | '.join(str(c) for c in row) + ' |' for row in rows]
    return '\n'.join(lines)

"""``quad-emergency bench``: run the benchmarks and write docs/benchmarks.md."""

import os

from ..benchmarks import SUITES
from .common import UsageError, output_file


def source_checkout_docs():
    """Return the checkout's docs/benchmarks.md if this package runs from a source checkout.

    A source checkout has ``setup.py`` and ``docs/benchmarks.md`` next to the package folder
    (an installed package has neither); returns None otherwise.
    """
    root = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    docs = os.path.join(root, 'docs', 'benchmarks.md')
    if os.path.isfile(os.path.join(root, 'setup.py')) and os.path.isfile(docs):
        return docs
    return None


def register(subparsers):
    """Add the ``bench`` subcommand."""
    p = subparsers.add_parser(
        'bench', help='run benchmarks, write a Markdown report (--out)',
        description='Run the benchmark suites and write a Markdown report to --out (nothing '
                    'is written without it). Naming the checkout\'s docs/benchmarks.md (as '
                    '`make bench` does) also rewrites the sections in docs/bench/ of the suites '
                    'run; a --quick smoke run cannot be written there.')
    p.add_argument('--suite', nargs='+', choices=SUITES, default=list(SUITES),
                   help='suites to run (default: all)')
    p.add_argument('--quick', action='store_true', help='fewer repetitions (smoke run)')
    p.add_argument('--out', default=None, type=output_file(('.md',)), metavar='FILE',
                   help='Markdown file to write (required; docs/benchmarks.md of the checkout '
                        'to update the docs)')
    p.set_defaults(func=_run)


def _run(args):
    from ..benchmarks.runner import run_suites
    docs = source_checkout_docs()
    out = args.out
    if out is None:
        hint = f' ({docs} to update the docs: make bench)' if docs else ''
        raise UsageError(f'--out is required: the Markdown file to write{hint}')
    # The per-suite sections live in docs/bench/ of the checkout only; a file named by --out
    # elsewhere gets the suites of this run and nothing is written beside it.
    in_docs = docs is not None and os.path.abspath(out) == docs
    if in_docs and args.quick:
        raise UsageError(f'--quick is a smoke run: its figures do not go into {docs}; give '
                         'another --out')
    section_dir = os.path.join(os.path.dirname(docs), 'bench') if in_docs else None
    print(f'[bench] writing {os.path.abspath(out)}', flush=True)
    run_suites(args.suite, out, quick=args.quick, section_dir=section_dir)
    return 0

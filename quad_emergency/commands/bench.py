"""``quad-emergency bench``: run the benchmarks and write docs/benchmarks.md."""

from ..benchmarks import SUITES


def register(subparsers):
    """Add the ``bench`` subcommand."""
    p = subparsers.add_parser('bench', help='run benchmarks, write docs/benchmarks.md')
    p.add_argument('--suite', nargs='+', choices=SUITES, default=list(SUITES),
                   help='suites to run (default: all)')
    p.add_argument('--quick', action='store_true', help='fewer repetitions (smoke run)')
    p.add_argument('--out', default='docs/benchmarks.md', help='Markdown file to write')
    p.set_defaults(func=_run)


def _run(args):
    from ..benchmarks.runner import run_suites
    run_suites(args.suite, args.out, quick=args.quick)
    return 0

"""The campaign folder: its identity, the rows streamed as runs finish, the final table.

Layout of DIR:

``campaign.json``
    What the campaign is: the campaign file's path and mapping, the seed, the runs asked for
    and the command line. ``--resume`` refuses a folder of another file or seed.
``parts/part-RUN.parquet``
    One small Parquet file per finished run, written to a temporary name and renamed, so a
    killed campaign leaves only whole files (a leftover ``*.tmp`` is ignored and removed).
``runs.parquet``
    The table (one row per run, sorted by ``run``): the parts merged by :meth:`compact` at the
    end of a campaign and when a report is built.

A run is done once its part (or its row in ``runs.parquet``) exists; :meth:`done` reads the
run indices of both, so a resumed campaign runs only what is missing and never a run twice.
"""

import glob
import json
import os

from ..core.campaign.run import BOOL_COLUMNS, INT_COLUMNS, ROW_COLUMNS, STRING_COLUMNS
from ..core.fileio import ConfigError

META = 'campaign.json'
TABLE = 'runs.parquet'
PARTS = 'parts'


class CampaignFolderError(ConfigError):
    """The output folder holds another campaign, or a campaign where none was expected."""


def schema():
    """Return the pyarrow schema of the table (:data:`ROW_COLUMNS` in order)."""
    import pyarrow as pa
    types = {**{c: pa.string() for c in STRING_COLUMNS}, **{c: pa.bool_() for c in BOOL_COLUMNS},
             **{c: pa.int64() for c in INT_COLUMNS}}
    return pa.schema([(c, types.get(c, pa.float64())) for c in ROW_COLUMNS])


class CampaignStore:
    """Read and write one campaign folder (see the module docstring).

    Parameters
    ----------
    out_dir : str
        The folder (created by :meth:`open`).
    """

    def __init__(self, out_dir):
        self.out_dir = os.fspath(out_dir)
        self.parts_dir = os.path.join(self.out_dir, PARTS)

    @property
    def meta_path(self):
        """Return the path of ``campaign.json``."""
        return os.path.join(self.out_dir, META)

    @property
    def table_path(self):
        """Return the path of ``runs.parquet``."""
        return os.path.join(self.out_dir, TABLE)

    def read_meta(self):
        """Return the campaign.json mapping, or None if the folder has none."""
        try:
            with open(self.meta_path, encoding='utf-8') as f:
                return json.load(f)
        except FileNotFoundError:
            return None

    def open(self, meta, resume):
        """Start (or, with ``resume``, continue) the campaign ``meta`` in this folder.

        ``meta`` has the keys ``config`` (the campaign file's mapping), ``config_file``,
        ``seed``, ``runs`` and ``command``. A new campaign needs a folder without a
        campaign; a resumed one the same ``config`` and ``seed`` (``runs`` may grow).

        Raises
        ------
        CampaignFolderError
            If the folder holds a campaign and ``resume`` is false, or a different one.
        """
        old = self.read_meta()
        if old is not None and not resume:
            raise CampaignFolderError(f'{self.out_dir}: holds a campaign already (seed '
                                      f'{old["seed"]}, {old["runs"]} runs); use --resume to '
                                      f'continue it or another --out')
        if old is not None:
            for key in ('config', 'seed'):
                if old[key] != meta[key]:
                    raise CampaignFolderError(
                        f'{self.out_dir}: --resume: the folder\'s campaign has another {key} '
                        f'({_short(old[key])} there, {_short(meta[key])} now)')
            meta = {**meta, 'runs': max(int(old['runs']), int(meta['runs']))}
        os.makedirs(self.parts_dir, exist_ok=True)
        for tmp in glob.glob(os.path.join(self.parts_dir, '*.tmp')):
            os.remove(tmp)                              # a write the kill interrupted
        _write_atomic(self.meta_path, json.dumps(meta, indent=2, sort_keys=True) + '\n')
        return meta

    def done(self):
        """Return the set of run indices with a stored row."""
        import pyarrow.parquet as pq
        runs = set()
        for path in self._files():
            runs.update(pq.read_table(path, columns=['run']).column('run').to_pylist())
        return runs

    def append(self, row):
        """Store one finished run's row (a dict of :data:`ROW_COLUMNS`) as its own part."""
        import pyarrow as pa
        import pyarrow.parquet as pq
        table = pa.Table.from_pylist([{c: row[c] for c in ROW_COLUMNS}], schema=schema())
        path = os.path.join(self.parts_dir, f'part-{int(row["run"]):07d}.parquet')
        pq.write_table(table, path + '.tmp')
        os.replace(path + '.tmp', path)

    def table(self):
        """Return the table of every stored run as a pandas DataFrame sorted by ``run``.

        A run stored twice (a kill between writing ``runs.parquet`` and removing its parts)
        appears once.
        """
        import pyarrow as pa
        import pyarrow.parquet as pq
        tables = [pq.read_table(p, schema=schema()) for p in self._files()]
        if not tables:
            return schema().empty_table().to_pandas()
        frame = pa.concat_tables(tables).to_pandas()
        frame = frame.drop_duplicates('run').sort_values('run').reset_index(drop=True)
        return frame

    def compact(self):
        """Merge the parts into ``runs.parquet`` (sorted by run) and remove them; return it."""
        import pyarrow as pa
        import pyarrow.parquet as pq
        frame = self.table()
        table = pa.Table.from_pandas(frame, schema=schema(), preserve_index=False)
        pq.write_table(table, self.table_path + '.tmp')
        os.replace(self.table_path + '.tmp', self.table_path)
        for path in glob.glob(os.path.join(self.parts_dir, 'part-*.parquet')):
            os.remove(path)
        return frame

    def _files(self):
        files = sorted(glob.glob(os.path.join(self.parts_dir, 'part-*.parquet')))
        return ([self.table_path] if os.path.exists(self.table_path) else []) + files


def existing_campaign(out_dir):
    """Return (store, campaign.json mapping, CampaignConfig) of the campaign in ``out_dir``.

    Raises
    ------
    CampaignFolderError
        If the folder holds no campaign.
    """
    from ..core.campaign.config import load_campaign_config
    store = CampaignStore(out_dir)
    meta = store.read_meta()
    if meta is None:
        raise CampaignFolderError(f'{out_dir}: holds no campaign (no campaign.json)')
    return store, meta, load_campaign_config(meta['config_file'])


def _write_atomic(path, text):
    with open(path + '.tmp', 'w', encoding='utf-8') as f:
        f.write(text)
    os.replace(path + '.tmp', path)


def _short(value):
    text = json.dumps(value, sort_keys=True)
    return text if len(text) <= 60 else text[:57] + '...'


__all__ = ['BOOL_COLUMNS', 'CampaignFolderError', 'CampaignStore', 'INT_COLUMNS',
           'STRING_COLUMNS', 'existing_campaign', 'schema']

"""The documented interfaces match the code: topic table, node executables."""

import os
import re

from quad_emergency.core.topics import NODES, TOPICS, markdown_table

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def _read(*parts):
    with open(os.path.join(ROOT, *parts), encoding='utf-8') as f:
        return f.read()


def test_docs_ros_holds_the_topic_contract_table():
    assert markdown_table() in _read('docs', 'ros.md')


def test_every_topic_and_node_is_documented_in_the_readme():
    readme = _read('README.md')
    for t in TOPICS:
        assert f'`{t.name}`' in readme, t.name
    for node in NODES:
        assert f'`{node}`' in readme, node


def test_setup_installs_one_executable_per_node():
    setup = _read('setup.py')
    names = re.search(r'NODES = \(([^)]*)\)', setup).group(1)
    assert tuple(re.findall(r"'([a-z_]+)'", names)) == NODES

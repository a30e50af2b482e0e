"""docs/foxglove_layout.json (the replay's panels for Foxglove/Lichtblick users) names only what a
recorded bag holds: every message path is a topic of bags/example (recorded by the recorder) and a
numeric field of that topic's schema as stored in the bag, every path plotted against the header
stamp is on a topic whose type has one, and the layout tree and the panel configs name the same
panels."""
from __future__ import annotations

import json
from pathlib import Path

import pytest

from nlg_sim_pkg.recording import cdr_layout
from nlg_sim_pkg.recording.mcap_scan import scan

REPO = Path(__file__).resolve().parents[2]
LAYOUT = REPO / 'docs' / 'foxglove_layout.json'
EXAMPLE = REPO / 'bags' / 'example' / 'example_0.mcap'
NUMERIC = set(cdr_layout.PRIMITIVES)


def schema_fields(types, type_name, prefix='', out=None):
    """{field path: (kind, is numeric)} of a type, nested types walked."""
    out = {} if out is None else out
    for field, (_, desc) in types[type_name][1]:
        path = f'{prefix}.{field}' if prefix else field
        if isinstance(desc, str):  # a nested message type
            out[path] = ('message', False)
            schema_fields(types, cdr_layout.normalise(desc), path, out)
        elif isinstance(desc, tuple) and isinstance(desc[0], str):
            out[path] = (desc[0], desc[0] in NUMERIC)
        else:
            out[path] = ('array', False)
    return out


def bag_fields():
    """{topic: {field path: (kind, is numeric)}} from the schemas stored in the example bag."""
    out = {}
    with scan(EXAMPLE) as s:
        for channel in s.channels.values():
            schema = s.schemas[channel.schema_id]
            name = cdr_layout.normalise(schema.name)
            out[channel.topic] = schema_fields(cdr_layout.parse_types(schema.data.decode(), name), name)
    return out


def message_paths(node):
    if isinstance(node, dict):
        for key, value in node.items():
            if key in ('paths',):
                yield from ((p['value'], p.get('timestampMethod')) for p in value)
            elif key == 'xAxisPath':
                yield value['value'], None
            else:
                yield from message_paths(value)
    elif isinstance(node, list):
        for item in node:
            yield from message_paths(item)


def tree_ids(node):
    if isinstance(node, str):
        return [node]
    return tree_ids(node['first']) + tree_ids(node['second'])


def test_every_message_path_is_a_numeric_field_of_a_recorded_topic():
    if not EXAMPLE.is_file():
        pytest.fail('bags/example is missing')
    layout = json.loads(LAYOUT.read_text())
    fields = bag_fields()
    paths = list(message_paths(layout['configById']))
    assert len(paths) >= 15, paths
    for value, stamp in paths:
        topic = max((t for t in fields if value.startswith(t + '.')), key=len, default=None)
        assert topic is not None, f'{value}: no recorded topic ({sorted(fields)})'
        field = value[len(topic) + 1:]
        assert field in fields[topic], f'{value}: {topic} has no field {field!r} ({sorted(fields[topic])})'
        assert fields[topic][field][1], f'{value}: {fields[topic][field][0]} is not a number to plot'
        if stamp == 'headerStamp':
            assert 'header.stamp' in fields[topic], f'{value}: plotted against a header stamp it lacks'


def test_the_layout_tree_and_the_panels_agree():
    layout = json.loads(LAYOUT.read_text())
    ids = tree_ids(layout['layout'])
    assert sorted(ids) == sorted(layout['configById']) and len(set(ids)) == len(ids)
    assert all('!' in i for i in ids), ids  # Foxglove's "<panel type>!<id>"

#!/usr/bin/env python3
"""An independent computation of REP 2011 type hashes, for test_dds_messages.

Reads every <package>/<Type>.msg under the directories given (a directory named msg counts as the
package of its parent), builds rosidl_generator_type_description's type description of each type and
prints "<package>/msg/<Type> RIHS01_<sha256>" per line. Written from rosidl_generator_type_description
(its field type ids, json.dumps separators and sorted references), with its own .msg parsing; it shares
no code with the C++ implementation it checks.
"""
import hashlib
import json
import pathlib
import re
import sys

PRIMITIVES = {
    'int8': 2, 'uint8': 3, 'char': 3, 'int16': 4, 'uint16': 5, 'int32': 6, 'uint32': 7, 'int64': 8,
    'uint64': 9, 'float32': 10, 'float64': 11, 'bool': 15, 'byte': 16, 'string': 17,
}
FIELD = re.compile(r'^(?P<base>[A-Za-z0-9_/]+(?:<=(?P<strmax>\d+))?)(?:\[(?P<array>\d*)\])?\s+(?P<name>\w+)')


def parse(package, text):
    fields = []
    for line in text.splitlines():
        line = line.split('#', 1)[0].strip()
        if not line:
            continue
        match = FIELD.match(line)
        if not match:
            raise ValueError(f'cannot parse {line!r}')
        if '=' in line[match.end('name'):] or '=' in match.group('name'):
            continue  # a constant
        base = match.group('base')
        field_type = {'type_id': 0, 'capacity': 0, 'string_capacity': 0, 'nested_type_name': ''}
        if match.group('strmax'):
            field_type['type_id'] = 21
            field_type['string_capacity'] = int(match.group('strmax'))
        elif base in PRIMITIVES:
            field_type['type_id'] = PRIMITIVES[base]
        else:
            pkg, _, name = base.rpartition('/')
            field_type['type_id'] = 1
            field_type['nested_type_name'] = f'{pkg or package}/msg/{name}'
        array = match.group('array')
        if array is not None:
            if array == '':
                field_type['type_id'] += 144
            else:
                field_type['type_id'] += 48
                field_type['capacity'] = int(array)
        fields.append({'name': match.group('name'), 'type': field_type})
    return fields


def main():
    types = {}
    for directory in sys.argv[1:]:
        for path in sorted(pathlib.Path(directory).glob('**/*.msg')):
            package = path.parent.parent.name if path.parent.name == 'msg' else path.parent.name
            types[f'{package}/msg/{path.stem}'] = parse(package, path.read_text())
    for name in sorted(types):
        references = set()
        queue = [f['type']['nested_type_name'] for f in types[name] if f['type']['nested_type_name']]
        while queue:
            nested = queue.pop()
            if nested not in references:
                references.add(nested)
                queue += [f['type']['nested_type_name'] for f in types[nested] if f['type']['nested_type_name']]
        description = {
            'type_description': {'type_name': name, 'fields': types[name]},
            'referenced_type_descriptions': [{'type_name': r, 'fields': types[r]} for r in sorted(references)],
        }
        text = json.dumps(description, separators=(', ', ': '))
        print(name, 'RIHS01_' + hashlib.sha256(text.encode('utf-8')).hexdigest())


if __name__ == '__main__':
    main()

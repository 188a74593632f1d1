#!/usr/bin/env python3
"""The messages are written twice: as IDL for Cyclone DDS (dds/idl/*.idl) and as ROS 2 .msg files
(dds/msg/<package>/*.msg, dds/formation_msgs/msg/*.msg), whose text is also what the type hashes and the
recordings' schemas are made from. Both must describe the same types: this compares every struct of
the IDL with its .msg, field by field (name, type, array or sequence, bound) and constant by constant,
and fails on a type that is in one and not in the other.

Usage: check_msg_idl.py DDS_DIR (the repository's dds/ folder)."""
import pathlib
import re
import sys

from doc_check import verdict

# ROS 2's .msg primitive types and the IDL type rosidl maps each one to.
MSG_PRIMITIVES = {
    "bool": "boolean", "byte": "octet", "char": "uint8", "float32": "float", "float64": "double",
    "int8": "int8", "uint8": "uint8", "int16": "int16", "uint16": "uint16", "int32": "int32",
    "uint32": "uint32", "int64": "int64", "uint64": "uint64", "string": "string", "wstring": "wstring",
}
IDL_PRIMITIVES = set(MSG_PRIMITIVES.values()) | {"short", "long", "unsigned long", "unsigned short"}


def strip_comments(text, marker):
    return "\n".join(line.split(marker, 1)[0] for line in text.splitlines())


def parse_idl(path):
    """{'pkg/msg/Name': {'fields': [(name, type)], 'constants': {NAME: (type, value)}}} of one IDL file."""
    text = strip_comments(path.read_text(), "//")
    text = "\n".join(line for line in text.splitlines() if not line.lstrip().startswith("#"))
    types, typedefs = {}, {}
    package = None
    for match in re.finditer(r"module\s+(\w+)\s*\{\s*module\s+msg\s*\{\s*module\s+dds_\s*\{", text):
        package = match.group(1)
    if package is None:
        raise SystemExit(f"{path}: no module <package>::msg::dds_")
    for match in re.finditer(r"typedef\s+([\w:]+)\s+(\w+)\[(\d+)\]\s*;", text):
        typedefs[match.group(2)] = (match.group(1), match.group(3))
    for match in re.finditer(r"@final\s+struct\s+(\w+)_\s*\{(.*?)\};", text, re.S):
        fields = []
        for declaration in filter(None, (d.strip() for d in match.group(2).split(";"))):
            type_text, name = declaration.rsplit(None, 1)
            fields.append((name, idl_type(type_text.strip(), typedefs, path)))
        types[f"{package}/msg/{match.group(1)}"] = {"fields": fields, "constants": {}}
    for match in re.finditer(r"module\s+(\w+)_Constants\s*\{(.*?)\};", text, re.S):
        constants = {}
        for declaration in filter(None, (d.strip() for d in match.group(2).split(";"))):
            constant = re.fullmatch(r"const\s+(\w+)\s+(\w+)\s*=\s*(.+)", declaration)
            if not constant:
                raise SystemExit(f"{path}: cannot read the constant '{declaration}'")
            constants[constant.group(2)] = (constant.group(1), constant.group(3).strip())
        types.setdefault(f"{package}/msg/{match.group(1)}", {"fields": [], "constants": {}})["constants"] = constants
    return types


def idl_type(text, typedefs, path):
    """A field's type as (element type, kind, bound); kind: 'one', 'array' (bound: its size),
    'sequence' (bound: its maximum or None); strings carry their bound in the element."""
    sequence = re.fullmatch(r"sequence<\s*([\w:<> ]+?)\s*(?:,\s*(\d+))?\s*>", text)
    if sequence:
        return (idl_element(sequence.group(1), path), "sequence", sequence.group(2))
    last = text.split("::")[-1]
    if last in typedefs:
        element, size = typedefs[last]
        return (idl_element(element, path), "array", size)
    return (idl_element(text, path), "one", None)


def idl_element(text, path):
    bounded = re.fullmatch(r"string\s*<\s*(\d+)\s*>", text)
    if bounded:
        return f"string<={bounded.group(1)}"
    if text in IDL_PRIMITIVES:
        return text
    scoped = re.fullmatch(r"(\w+)::msg::dds_::(\w+)_", text)
    if not scoped:
        raise SystemExit(f"{path}: cannot read the type '{text}'")
    return f"{scoped.group(1)}/msg/{scoped.group(2)}"


def parse_msg(path, package):
    fields, constants = [], {}
    for line in strip_comments(path.read_text(), "#").splitlines():
        line = line.strip()
        if not line:
            continue
        constant = re.fullmatch(r"(\S+)\s+(\w+)\s*=\s*(.+)", line)
        if constant:
            constants[constant.group(2)] = (msg_element(constant.group(1), package, path), constant.group(3).strip())
            continue
        # A default value (Quaternion's w 1.0) is not part of the wire layout: it is not compared.
        declaration = re.fullmatch(r"(\S+)\s+(\w+)(?:\s+(.+))?", line)
        if not declaration:
            raise SystemExit(f"{path}: cannot read the line '{line}'")
        fields.append((declaration.group(2), msg_type(declaration.group(1), package, path)))
    return {"fields": fields, "constants": constants}


def msg_type(text, package, path):
    array = re.fullmatch(r"(.+?)\[(<=)?(\d*)\]", text)
    if array:
        element = msg_element(array.group(1), package, path)
        if array.group(3) and not array.group(2):
            return (element, "array", array.group(3))
        return (element, "sequence", array.group(3) or None)
    return (msg_element(text, package, path), "one", None)


def msg_element(text, package, path):
    bounded = re.fullmatch(r"string<=(\d+)", text)
    if bounded:
        return text
    if text in MSG_PRIMITIVES:
        return MSG_PRIMITIVES[text]
    if text == "Header":
        return "std_msgs/msg/Header"
    parts = text.split("/")
    if len(parts) == 1:
        return f"{package}/msg/{parts[0]}"
    if len(parts) == 2:
        return f"{parts[0]}/msg/{parts[1]}"
    if len(parts) == 3 and parts[1] == "msg":
        return text
    raise SystemExit(f"{path}: cannot read the type '{text}'")


def main():
    dds = pathlib.Path(sys.argv[1])
    idl = {}
    for path in sorted((dds / "idl").glob("*.idl")):
        idl.update(parse_idl(path))
    msg = {}
    for path in sorted((dds / "msg").glob("*/*.msg")):
        msg[f"{path.parent.name}/msg/{path.stem}"] = (path, parse_msg(path, path.parent.name))
    for path in sorted((dds / "formation_msgs" / "msg").glob("*.msg")):
        msg[f"formation_msgs/msg/{path.stem}"] = (path, parse_msg(path, "formation_msgs"))

    failures = []
    for name in sorted(set(idl) - set(msg)):
        failures.append(f"{name}: in dds/idl but has no .msg file")
    for name in sorted(set(msg) - set(idl)):
        failures.append(f"{name}: {msg[name][0]} has no IDL struct")
    for name in sorted(set(idl) & set(msg)):
        from_msg = msg[name][1]
        if idl[name]["fields"] != from_msg["fields"]:
            failures.append(f"{name}: the fields differ\n  IDL:  {idl[name]['fields']}\n  .msg: {from_msg['fields']}")
        if idl[name]["constants"] != from_msg["constants"]:
            failures.append(f"{name}: the constants differ\n  IDL:  {idl[name]['constants']}\n  .msg: {from_msg['constants']}")
    return verdict(failures, f"{len(idl)} message types agree field by field between dds/idl and their .msg files")


if __name__ == "__main__":
    sys.exit(main())

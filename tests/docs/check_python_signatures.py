#!/usr/bin/env python3
"""The signatures docs/python.md gives for the module's functions are the module's: every `name(...)` of
a function of formation.__all__ in the page must have the function's parameters, in order, with the same
kinds (positional or keyword-only) and defaults; and every function of the module must be in the page.

Usage (PYTHONPATH holding the built module): check_python_signatures.py docs/python.md"""
import ast
import inspect
import re
import sys

from doc_check import verdict

import formation

REQUIRED = object()  # a parameter without a default


def documented(text):
    """{name: [the signatures written for it]} of the module's functions in the page."""
    functions = {name for name in formation.__all__ if inspect.isfunction(getattr(formation, name))}
    found = {}
    for match in re.finditer(r"`(\w+)\(([^`]*)\)`", text):
        if match.group(1) in functions:
            found.setdefault(match.group(1), []).append(match.group(2))
    return functions, found


def parameters_of_text(name, arguments):
    tree = ast.parse(f"def {name}({arguments}): pass").body[0].args
    listed = [(a.arg, "positional") for a in tree.posonlyargs + tree.args]
    defaults = [REQUIRED] * (len(listed) - len(tree.defaults)) + [ast.literal_eval(d) for d in tree.defaults]
    listed = [(n, k, d) for (n, k), d in zip(listed, defaults)]
    for argument, default in zip(tree.kwonlyargs, tree.kw_defaults):
        listed.append((argument.arg, "keyword", REQUIRED if default is None else ast.literal_eval(default)))
    return listed


def parameters_of_function(function):
    listed = []
    for parameter in inspect.signature(function).parameters.values():
        kind = "keyword" if parameter.kind is inspect.Parameter.KEYWORD_ONLY else "positional"
        default = REQUIRED if parameter.default is inspect.Parameter.empty else parameter.default
        listed.append((parameter.name, kind, default))
    return listed


def main():
    text = open(sys.argv[1], encoding="utf-8").read()
    functions, found = documented(text)
    failures = [f"formation.{name} is not in {sys.argv[1]}" for name in sorted(functions - set(found))]
    for name, signatures in sorted(found.items()):
        actual = parameters_of_function(getattr(formation, name))
        for arguments in signatures:
            written = parameters_of_text(name, arguments)
            if written != actual:
                failures.append(f"{name}({arguments}) in the page; the module's: {name}{inspect.signature(getattr(formation, name))}")
    return verdict(failures, f"{len(found)} functions documented with the module's signatures")


if __name__ == "__main__":
    sys.exit(main())

"""The type stub describes the module as it is: the same public names, classes and members."""

import ast
import inspect
import pathlib

import formation


def stub_tree():
    return ast.parse((pathlib.Path(formation.__file__).parent / "__init__.pyi").read_text())


def test_the_stub_names_every_public_name_and_no_other():
    tree = stub_tree()
    names = {node.name for node in tree.body if isinstance(node, (ast.FunctionDef, ast.ClassDef))}
    typing_only = {"Reference", "ScalarReference", "PathPoints", "ProfileSamples", "Localization"}
    assert names - typing_only == set(formation.__all__)


def test_the_stub_members_exist_and_the_functions_take_the_stubs_parameters():
    for node in stub_tree().body:
        if isinstance(node, ast.ClassDef) and hasattr(formation, node.name) and node.name not in ("ScenarioError", "InfeasiblePlanError"):
            cls = getattr(formation, node.name)
            for member in node.body:
                if isinstance(member, ast.FunctionDef):
                    assert hasattr(cls, member.name), f"{node.name}.{member.name}"
        if isinstance(node, ast.FunctionDef):
            stub_parameters = [a.arg for a in node.args.args + node.args.kwonlyargs]
            assert list(inspect.signature(getattr(formation, node.name)).parameters) == stub_parameters, node.name


def test_the_stubs_default_values_are_the_modules():
    # The module takes its building blocks' defaults from the core; the stub spells them out for readers.
    for node in stub_tree().body:
        if not isinstance(node, ast.FunctionDef):
            continue
        signature = inspect.signature(getattr(formation, node.name))
        positional = node.args.args[len(node.args.args) - len(node.args.defaults):]
        pairs = list(zip(positional, node.args.defaults)) + list(zip(node.args.kwonlyargs, node.args.kw_defaults))
        for arg, default in pairs:
            if isinstance(default, ast.Constant) and default.value is not Ellipsis:
                actual = signature.parameters[arg.arg].default
                assert actual == default.value and type(actual) is type(default.value), f"{node.name}({arg.arg}={actual!r})"

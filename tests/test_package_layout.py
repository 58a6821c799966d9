"""Knowledge of a concrete task lives in its file under tasks/ and nowhere else in the package."""
import ast
from pathlib import Path

import torchrl_prorl
from torchrl_prorl.tasks import TASKS

PACKAGE = Path(torchrl_prorl.__file__).parent


def _code_names_and_strings(tree: ast.AST):
    """Names, attributes and string constants of the code, docstrings left out."""
    docstrings = {
        id(node.body[0].value)
        for node in ast.walk(tree)
        if isinstance(node, (ast.Module, ast.ClassDef, ast.FunctionDef, ast.AsyncFunctionDef))
        and node.body
        and isinstance(node.body[0], ast.Expr)
        and isinstance(node.body[0].value, ast.Constant)
    }
    for node in ast.walk(tree):
        if isinstance(node, ast.Name):
            yield node.id
        elif isinstance(node, ast.Attribute):
            yield node.attr
        elif isinstance(node, ast.alias):
            yield node.name.split(".")[-1]
        elif isinstance(node, ast.Constant) and isinstance(node.value, str):
            if id(node) not in docstrings:
                yield node.value


def test_no_module_outside_tasks_names_a_concrete_task():
    concrete = {cls.__name__ for cls in TASKS.values()} | set(TASKS)
    concrete |= {cls.gym_id for cls in TASKS.values()}
    offenders = {}
    for path in PACKAGE.rglob("*.py"):
        # tasks/ defines them; the package's __init__ re-exports the paper's two by name
        if path.relative_to(PACKAGE).parts[0] in ("tasks", "__init__.py"):
            continue
        found = concrete & set(_code_names_and_strings(ast.parse(path.read_text())))
        if found:
            offenders[str(path.relative_to(PACKAGE))] = sorted(found)
    assert not offenders, f"concrete tasks named outside tasks/: {offenders}"

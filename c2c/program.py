"""LLM-written programs are untrusted: take the code out of a reply, check it, load it.

The check is static (the syntax tree) and says, in words fit for the model's
next prompt, what was wrong and on which line. What passes may only
``import math``; it gets its own copy of ``math``, a small set of safe
builtins, and whatever names the caller provides (``objects`` for policies).
Running a loaded program is contained separately, in a child process with
time and memory limits (:mod:`c2c.sandbox`): a check cannot prove that a
program halts.
"""
from __future__ import annotations

import ast
import builtins as _builtins
import hashlib
import math as _math
import re
import types
from dataclasses import dataclass, field
from typing import Any, Callable

ALLOWED_MODULES = ("math",)

# Names whose use, even without calling them, reaches outside the program.
FORBIDDEN_NAMES = frozenset({
    "exec", "eval", "compile", "open", "globals", "locals", "vars", "dir", "input", "breakpoint",
    "help", "exit", "quit", "memoryview", "setattr", "delattr", "object", "super", "id",
    "classmethod", "staticmethod", "__import__", "__builtins__", "__loader__", "__spec__",
})
# Attributes that lead to frames, code objects or the interpreter (besides every dunder).
FORBIDDEN_ATTRIBUTES = frozenset({
    "gi_frame", "gi_code", "gi_yieldfrom", "gi_running", "cr_frame", "cr_code", "cr_await",
    "ag_frame", "ag_code", "ag_await", "f_globals", "f_locals", "f_builtins", "f_back", "f_code",
    "f_trace", "tb_frame", "tb_next", "co_code", "co_consts", "func_globals", "func_code", "mro",
    "format_map", "with_traceback",
})

SAFE_BUILTINS = (
    "abs", "all", "any", "bin", "bool", "callable", "chr", "complex", "dict", "divmod", "enumerate",
    "filter", "float", "format", "frozenset", "hasattr", "hash", "hex", "int", "isinstance",
    "issubclass", "iter", "len", "list", "map", "max", "min", "next", "oct", "ord", "pow", "property",
    "range", "repr", "reversed", "round", "set", "slice", "sorted", "str", "sum", "tuple", "zip",
    "True", "False", "None", "NotImplemented", "Ellipsis",
    "ArithmeticError", "AssertionError", "AttributeError", "Exception", "IndexError", "KeyError",
    "LookupError", "NameError", "NotImplementedError", "OverflowError", "RecursionError",
    "RuntimeError", "StopIteration", "TypeError", "ValueError", "ZeroDivisionError",
)

_FENCE = re.compile(r"```[ \t]*(?:python|py|python3)?[ \t]*\n(.*?)(?:```|\Z)", re.DOTALL | re.IGNORECASE)


class ProgramError(Exception):
    """A reply holds no usable program, or its program was rejected.

    ``str(error)`` is written to be shown to the model in its next prompt.
    """

    def __init__(self, message: str, problems: list[str] | None = None):
        super().__init__(message)
        self.problems = problems or []


def extract_code(reply: str, entry: str = "policy") -> str:
    """The fenced Python block of ``reply`` that defines ``entry`` (else the first block).

    A reply with no fence is taken whole if it parses and defines ``entry``.
    A final block left open (a reply cut off mid-code) is taken as it is.
    """
    blocks = [b for b in _FENCE.findall(reply) if b.strip()]
    defining = [b for b in blocks if re.search(rf"^\s*def\s+{re.escape(entry)}\s*\(", b, re.MULTILINE)]
    if defining:
        return defining[-1].strip("\n") + "\n"
    if blocks:
        return blocks[0].strip("\n") + "\n"
    if re.search(rf"^def\s+{re.escape(entry)}\s*\(", reply, re.MULTILINE):
        return reply.strip("\n") + "\n"
    raise ProgramError(f"the reply contains no ```python code block defining `{entry}`; "
                       f"return exactly one fenced ```python block with `def {entry}(...)`")


def check(source: str, entry: str = "policy", arity: int = 1) -> None:
    """Raise :class:`ProgramError` listing every rule ``source`` breaks."""
    try:
        tree = ast.parse(source, filename="controller.py")
    except SyntaxError as e:
        raise ProgramError(f"the program does not parse: {e.msg} at line {e.lineno}"
                           + (f": {e.text.strip()!r}" if e.text else "")) from None
    problems = [f"line {node.lineno}: {why}" for node, why in _violations(tree)]
    fn = next((n for n in tree.body if isinstance(n, ast.FunctionDef) and n.name == entry), None)
    if fn is None:
        problems.append(f"the program must define a top-level function `{entry}`")
    else:
        a = fn.args
        positional = len(a.posonlyargs) + len(a.args)
        required = positional - len(a.defaults)
        if not (required <= arity <= positional or (a.vararg and required <= arity)):
            problems.append(f"line {fn.lineno}: `{entry}` must accept exactly {arity} argument(s)")
    if problems:
        raise ProgramError("the program was rejected:\n" + "\n".join(f"- {p}" for p in problems), problems)


def _violations(tree: ast.AST):
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for alias in node.names:
                if alias.name not in ALLOWED_MODULES:
                    yield node, f"`import {alias.name}` is not allowed; only `import math` is available"
        elif isinstance(node, ast.ImportFrom):
            if node.module not in ALLOWED_MODULES or node.level:
                yield node, (f"`from {'.' * node.level}{node.module or ''} import ...` is not allowed; "
                             "only `import math` is available (objects() is already in scope)")
        elif isinstance(node, ast.Attribute):
            if node.attr.startswith("__") or node.attr in FORBIDDEN_ATTRIBUTES:
                yield node, f"attribute `.{node.attr}` is not allowed (dunder and interpreter internals)"
        elif isinstance(node, ast.Name):
            if node.id in FORBIDDEN_NAMES:
                yield node, f"`{node.id}` is not available to controllers"
            elif node.id.startswith("__"):
                yield node, f"names beginning with '__' such as `{node.id}` are not available"
        elif isinstance(node, ast.Call) and isinstance(node.func, ast.Name) and node.func.id in ("getattr", "hasattr"):
            name = node.args[1] if len(node.args) > 1 else None
            if not (isinstance(name, ast.Constant) and isinstance(name.value, str)):
                yield node, f"`{node.func.id}` needs a constant attribute name (a string literal)"
            elif name.value.startswith("__") or name.value in FORBIDDEN_ATTRIBUTES:
                yield node, f"`{node.func.id}(..., {name.value!r})` is not allowed"
        elif isinstance(node, (ast.AsyncFunctionDef, ast.Await, ast.AsyncFor, ast.AsyncWith)):
            yield node, "async code is not supported in controllers"
        elif isinstance(node, (ast.Global, ast.Nonlocal)):
            bad = [n for n in node.names if n.startswith("__")]
            if bad:
                yield node, f"names beginning with '__' ({', '.join(bad)}) are not available"


def _safe_getattr(obj: Any, name: str, *default: Any) -> Any:
    if not isinstance(name, str) or name.startswith("__") or name in FORBIDDEN_ATTRIBUTES:
        raise AttributeError(f"attribute {name!r} is not available to controllers")
    return getattr(obj, name, *default)


def _safe_hasattr(obj: Any, name: str) -> bool:
    if not isinstance(name, str) or name.startswith("__") or name in FORBIDDEN_ATTRIBUTES:
        return False
    return hasattr(obj, name)


def _safe_type(obj: Any) -> type:
    return type(obj)


def _quiet_print(*args: Any, **kwargs: Any) -> None:
    """Controllers may print; nothing is shown and nothing is written."""


def _math_copy() -> types.ModuleType:
    m = types.ModuleType("math")
    for k in dir(_math):
        if not k.startswith("_"):
            setattr(m, k, getattr(_math, k))
    return m


def namespace(extra: dict[str, Any] | None = None) -> dict[str, Any]:
    """A fresh module namespace for one program: safe builtins, its own ``math``, and ``extra``."""
    own_math = _math_copy()

    def _import(name, globals=None, locals=None, fromlist=(), level=0):
        if name in ALLOWED_MODULES and not level:
            return own_math
        raise ImportError(f"only `import math` is available to controllers, not {name!r}")

    b = {k: getattr(_builtins, k) for k in SAFE_BUILTINS}
    b.update(getattr=_safe_getattr, hasattr=_safe_hasattr, type=_safe_type, print=_quiet_print,
             __import__=_import, __build_class__=_builtins.__build_class__)
    ns = {"__builtins__": b, "__name__": "controller", "math": own_math}
    ns.update(extra or {})
    return ns


def default_extras(entry: str) -> dict[str, Any]:
    """What a program of this kind finds in scope: the object API for policies."""
    if entry == "policy":
        from c2c.schema import objects
        return {"objects": objects}
    return {}


@dataclass
class Program:
    """A checked, loaded program: its source, its entry function, and its content digest."""

    source: str
    entry: str = "policy"
    fn: Callable = field(default=None, repr=False)
    namespace: dict = field(default=None, repr=False)

    @property
    def digest(self) -> str:
        return hashlib.sha256(self.source.encode("utf-8")).hexdigest()[:16]

    def __call__(self, *args: Any) -> Any:
        return self.fn(*args)


def load(source: str, entry: str = "policy", arity: int | None = None,
         extras: dict[str, Any] | None = None) -> Program:
    """Check ``source`` and execute it in a fresh namespace; return the :class:`Program`.

    Module-level code runs here, in this process: callers that may meet
    hostile module code (every LLM reply) should use :func:`c2c.sandbox.load_contained`,
    which runs it first in a child process under limits.
    """
    arity = arity if arity is not None else (2 if entry == "terms" else 1)
    check(source, entry, arity)
    ns = namespace(default_extras(entry) if extras is None else extras)
    code = compile(source, "controller.py", "exec")
    try:
        exec(code, ns)
    except Exception as e:
        raise ProgramError(f"the program failed while loading: {type(e).__name__}: {e}") from None
    fn = ns.get(entry)
    if not callable(fn):
        raise ProgramError(f"`{entry}` is not a function after loading the program")
    return Program(source=source, entry=entry, fn=fn, namespace=ns)

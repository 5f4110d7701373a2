"""LLM-written programs are untrusted: take the code out of a reply, check it, load it.

The check is static (the syntax tree) and says, in words fit for the model's
next prompt, what was wrong and on which line. What passes may only
``import math``; it gets its own copy of ``math``, a small set of safe
builtins, and whatever names the caller provides (``objects`` for policies).
The check is an allowlist: only the syntax in :data:`ALLOWED_NODES`, no
dunder identifier anywhere (names, attributes, definitions, keywords, match
patterns, strings), ``.format`` only on literals whose fields read no
attributes. Loading and running happen only in a contained child process
(:mod:`c2c.sandbox`): a check cannot prove that a program halts, and the
operating system, not this check, is the wall.
"""
from __future__ import annotations

import ast
import builtins as _builtins
import hashlib
import math as _math
import re
import string
import types
from dataclasses import dataclass, field
from typing import Any, Callable

from c2c.errors import C2CError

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
    "f_trace", "f_lasti", "f_lineno", "tb_frame", "tb_next", "tb_lasti", "co_code", "co_consts",
    "co_names", "co_filename", "func_globals", "func_code", "func_closure", "cell_contents", "mro",
    "format_map", "with_traceback", "gi_suspended", "cr_origin", "ag_running",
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


class ProgramError(C2CError):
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


MAX_SOURCE_CHARS = 100_000       # a program longer than this is rejected unread (a reply holds ~16k)
MAX_DEPTH = 100                  # deeper nesting of the syntax tree is rejected

# The syntax a program may use: everything else is rejected (an allowlist, not a denylist).
ALLOWED_NODES = frozenset(getattr(ast, n) for n in (
    "Module", "Expr", "FunctionDef", "ClassDef", "Lambda", "arguments", "arg", "keyword", "Return",
    "Assign", "AugAssign", "AnnAssign", "Delete", "For", "While", "If", "Break", "Continue", "Pass",
    "Try", "ExceptHandler", "Raise", "Assert", "Import", "ImportFrom", "alias", "Global", "Nonlocal",
    "BoolOp", "BinOp", "UnaryOp", "Compare", "IfExp", "NamedExpr", "Call", "Attribute", "Subscript",
    "Slice", "Starred", "Name", "List", "Tuple", "Dict", "Set", "ListComp", "SetComp", "DictComp",
    "GeneratorExp", "comprehension", "Constant", "JoinedStr", "FormattedValue",
    "Match", "match_case", "MatchValue", "MatchSingleton", "MatchSequence", "MatchMapping", "MatchClass",
    "MatchStar", "MatchAs", "MatchOr",
    "Load", "Store", "Del", "And", "Or", "Add", "Sub", "Mult", "MatMult", "Div", "Mod", "Pow", "LShift",
    "RShift", "BitOr", "BitXor", "BitAnd", "FloorDiv", "Invert", "Not", "UAdd", "USub", "Eq", "NotEq",
    "Lt", "LtE", "Gt", "GtE", "Is", "IsNot", "In", "NotIn"))
_UNSUPPORTED = {"AsyncFunctionDef": "async code", "Await": "async code", "AsyncFor": "async code",
                "AsyncWith": "async code", "With": "`with` blocks", "Yield": "generator functions (`yield`)",
                "YieldFrom": "generator functions (`yield from`)", "TryStar": "`except*`",
                "withitem": "`with` blocks"}
# Identifier fields of the syntax tree: where a name can appear as a plain string.
_IDENTIFIER_FIELDS = ("name", "id", "attr", "arg", "asname", "module", "rest")
_DUNDER_TEXT = re.compile(r"__\w+__")
# Attribute names a program may not use even on its own objects (besides every dunder).
RESTRICTED_ATTRIBUTES = FORBIDDEN_ATTRIBUTES | {"format", "format_map"}


def parse(source: str) -> ast.Module:
    """The syntax tree of ``source``; every way parsing can fail is a :class:`ProgramError`."""
    if len(source) > MAX_SOURCE_CHARS:
        raise ProgramError(f"the program is {len(source):,} characters long; the limit is {MAX_SOURCE_CHARS:,}")
    try:
        return ast.parse(source, filename="controller.py")
    except SyntaxError as e:
        raise ProgramError(f"the program does not parse: {e.msg} at line {e.lineno}"
                           + (f": {e.text.strip()[:200]!r}" if e.text else "")) from None
    except (RecursionError, MemoryError):
        raise ProgramError("the program is nested too deeply to parse; write flatter code") from None
    except (ValueError, OverflowError) as e:
        raise ProgramError(f"the program does not parse: {e}") from None


def check(source: str, entry: str = "policy", arity: int = 1) -> None:
    """Raise :class:`ProgramError` listing every rule ``source`` breaks."""
    tree = parse(source)
    found = sorted(_violations(tree), key=lambda v: v[0])
    problems = list(dict.fromkeys(f"line {line}: {why}" for line, why in found))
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
        shown = problems[:20] + ([f"... and {len(problems) - 20} more"] if len(problems) > 20 else [])
        raise ProgramError("the program was rejected:\n" + "\n".join(f"- {p}" for p in shown), problems)


def _depths(tree: ast.AST):
    """(node, depth, line) for every node, without recursion; ``line`` is the nearest line number."""
    stack = [(tree, 0, 1)]
    while stack:
        node, depth, line = stack.pop()
        line = getattr(node, "lineno", line)
        yield node, depth, line
        stack.extend((child, depth + 1, line) for child in ast.iter_child_nodes(node))


def _violations(tree: ast.AST):
    for node, depth, line in _depths(tree):
        for why in _why(node, depth):
            yield line, why
        if depth > MAX_DEPTH:
            return


def _why(node: ast.AST, depth: int):
    """What is wrong with one node (nothing, usually)."""
    if depth > MAX_DEPTH:
        yield f"the code is nested more than {MAX_DEPTH} levels deep; write flatter code"
        return
    kind = type(node).__name__
    if type(node) not in ALLOWED_NODES:
        yield f"not supported in controllers: {_UNSUPPORTED.get(kind, f'`{kind}` syntax')}"
        return
    yield from _names(node)
    if isinstance(node, ast.Import):
        for alias in node.names:
            if alias.name not in ALLOWED_MODULES:
                yield f"`import {alias.name}` is not allowed; only `import math` is available"
    elif isinstance(node, ast.ImportFrom):
        if node.module not in ALLOWED_MODULES or node.level:
            yield (f"`from {'.' * node.level}{node.module or ''} import ...` is not allowed; "
                         "only `import math` is available (objects() is already in scope)")
    elif isinstance(node, ast.Attribute):
        if node.attr in ("format", "format_map") and not _plain_format(node):
            yield (f"`.{node.attr}` is allowed only on a string literal whose fields read no "
                         "attributes; use an f-string")
        elif node.attr in FORBIDDEN_ATTRIBUTES:
            yield f"attribute `.{node.attr}` is not allowed (dunder and interpreter internals)"
    elif isinstance(node, ast.Name) and node.id in FORBIDDEN_NAMES:
        yield f"`{node.id}` is not available to controllers"
    elif isinstance(node, ast.MatchClass):
        for name in node.kwd_attrs:
            if name.startswith("__") or name in RESTRICTED_ATTRIBUTES:
                yield f"the class pattern keyword `{name}` is not allowed"
    elif isinstance(node, ast.Constant) and isinstance(node.value, str) and _DUNDER_TEXT.search(node.value):
        yield "strings naming dunder attributes (such as '__class__') are not allowed"
    elif isinstance(node, ast.Call) and isinstance(node.func, ast.Name) and node.func.id in ("getattr", "hasattr"):
        name = node.args[1] if len(node.args) > 1 else None
        if not (isinstance(name, ast.Constant) and isinstance(name.value, str)):
            yield f"`{node.func.id}` needs a constant attribute name (a string literal)"
        elif name.value.startswith("__") or name.value in RESTRICTED_ATTRIBUTES:
            yield f"`{node.func.id}(..., {name.value!r})` is not allowed"


def _names(node: ast.AST):
    """Dunder identifiers anywhere: names, attributes, definitions, arguments, keywords, patterns."""
    for field_name in _IDENTIFIER_FIELDS:
        value = getattr(node, field_name, None)
        if not (isinstance(value, str) and value.startswith("__")):
            continue
        if field_name == "attr":
            yield f"attribute `.{value}` is not allowed (dunder and interpreter internals)"
        elif not (isinstance(node, ast.Name) and value in FORBIDDEN_NAMES):   # those are named below
            yield f"names beginning with '__' such as `{value}` are not available"
    if isinstance(node, (ast.Global, ast.Nonlocal)):
        bad = [n for n in node.names if n.startswith("__")]
        if bad:
            yield f"names beginning with '__' ({', '.join(bad)}) are not available"


def _plain_format(node: ast.Attribute) -> bool:
    """``"...".format`` on a literal whose replacement fields read no attributes."""
    if node.attr != "format" or not (isinstance(node.value, ast.Constant) and isinstance(node.value.value, str)):
        return False
    pending = [node.value.value]
    while pending:
        try:
            fields = list(string.Formatter().parse(pending.pop()))
        except ValueError:
            return False
        for _, field_name, spec, _ in fields:
            if field_name and "." in field_name:
                return False
            if spec and "{" in spec:
                pending.append(spec)
    return True


def _safe_getattr(obj: Any, name: str, *default: Any) -> Any:
    if not isinstance(name, str) or name.startswith("__") or name in RESTRICTED_ATTRIBUTES:
        raise AttributeError(f"attribute {name!r} is not available to controllers")
    return getattr(obj, name, *default)


def _safe_hasattr(obj: Any, name: str) -> bool:
    if not isinstance(name, str) or name.startswith("__") or name in RESTRICTED_ATTRIBUTES:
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


def policy_extras(env=None) -> dict[str, Any]:
    """What a policy finds in scope when it plays ``env``: the object API of the env's conventions.

    Atari envs made with ``conventions="reference"`` give the reference's object API
    (:class:`c2c.schema.ReferenceObjects`); every other env, and ``env=None``, c2c's.
    """
    from c2c.schema import objects
    return {"objects": getattr(getattr(env, "unwrapped", env), "object_api", objects)}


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

    Module-level code runs here, so this works only inside a contained child
    (:func:`c2c.sandbox.run`): the host never executes a program. Elsewhere it
    raises ``RuntimeError``; :func:`c2c.sandbox.trial` checks a program from the host.
    """
    from c2c import sandbox
    if not sandbox.inside():
        raise RuntimeError("program.load executes untrusted code and works only inside a contained child "
                           "(call it from a target of c2c.sandbox.run; use c2c.sandbox.trial to check a program)")
    arity = arity if arity is not None else (2 if entry == "terms" else 1)
    check(source, entry, arity)
    ns = namespace(default_extras(entry) if extras is None else extras)
    code = compile(source, "controller.py", "exec")
    try:
        exec(code, ns)
    except Exception as e:
        from c2c.sandbox import describe
        raise ProgramError(f"the program failed while loading: {describe(e)}") from None
    fn = ns.get(entry)
    if not callable(fn):
        raise ProgramError(f"`{entry}` is not a function after loading the program")
    return Program(source=source, entry=entry, fn=fn, namespace=ns)

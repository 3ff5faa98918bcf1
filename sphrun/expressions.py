"""Initial fields given as formulas of position, e.g. the Taylor-Green vortex

    velocity: ["-cos(2*pi*x) * sin(2*pi*y)", "sin(2*pi*x) * cos(2*pi*y)"]

A formula is data, not code: it computes one value per particle from numbers,
the coordinates ``x, y, z``, the constants ``pi`` and ``e``, arithmetic
(``+ - * / ** % //``), single comparisons (``x < 0.5``, 1 where true and 0
where false) and the functions in :data:`FUNCTIONS`, each called with its
fixed number of positional arguments.  Nothing else is accepted: no keyword
arguments (numpy's ``out=``), no indexing or attributes, no ``a if c else b``
or chained comparisons (use ``where(c, a, b)``), no other names.

Bounds before evaluation: at most :data:`MAX_LENGTH` characters,
:data:`MAX_NODES` syntax nodes and :data:`MAX_DEPTH` levels of nesting;
integer literals up to :data:`MAX_INTEGER` and literal exponents up to
:data:`MAX_EXPONENT` in size.  The formula is evaluated by walking its checked
tree (never ``eval``), vectorised over the particles, in float64 throughout:
``9**9**9`` is an overflow to infinity, not a billion-digit integer, and a
division by zero an infinity, both reported by the caller as a value that is
not finite.  Every problem is a :class:`FormulaError` of one line.
"""

from __future__ import annotations

import ast
import warnings
from typing import Callable

import numpy as np

#: name -> (function, number of arguments)
FUNCTIONS = {
    "sin": (np.sin, 1), "cos": (np.cos, 1), "tan": (np.tan, 1), "exp": (np.exp, 1), "log": (np.log, 1),
    "sqrt": (np.sqrt, 1), "abs": (np.abs, 1), "tanh": (np.tanh, 1), "sinh": (np.sinh, 1), "cosh": (np.cosh, 1),
    "arctan": (np.arctan, 1), "arctan2": (np.arctan2, 2), "minimum": (np.minimum, 2), "maximum": (np.maximum, 2),
    "where": (lambda c, a, b: np.where(c != 0.0, a, b), 3),
}
CONSTANTS = {"pi": np.pi, "e": np.e}
COORDS = ("x", "y", "z")

MAX_LENGTH = 2000
MAX_NODES = 500
MAX_DEPTH = 64
MAX_INTEGER = 10**15
MAX_EXPONENT = 1000

_BINOPS = {ast.Add: np.add, ast.Sub: np.subtract, ast.Mult: np.multiply, ast.Div: np.divide, ast.Pow: np.power,
           ast.Mod: np.mod, ast.FloorDiv: np.floor_divide}
_UNARY = {ast.USub: np.negative, ast.UAdd: np.positive}
_COMPARE = {ast.Lt: np.less, ast.LtE: np.less_equal, ast.Gt: np.greater, ast.GtE: np.greater_equal,
            ast.Eq: np.equal, ast.NotEq: np.not_equal}
_REFUSED = {
    ast.IfExp: "'a if c else b' is not allowed in a formula; use where(c, a, b)",
    ast.BoolOp: "'and' / 'or' are not allowed in a formula; multiply comparisons, or use minimum/maximum",
    ast.Subscript: "indexing is not allowed in a formula",
    ast.Attribute: "attributes are not allowed in a formula",
    ast.keyword: "keyword arguments are not allowed in a formula",
    ast.Starred: "'*' arguments are not allowed in a formula",
}


class FormulaError(ValueError):
    """A formula that is refused or cannot be evaluated (one line)."""


def _number(node: ast.AST):
    """The value of a literal number, possibly signed, else None."""
    sign = 1
    while isinstance(node, ast.UnaryOp) and isinstance(node.op, (ast.USub, ast.UAdd)):
        sign = -sign if isinstance(node.op, ast.USub) else sign
        node = node.operand
    if isinstance(node, ast.Constant) and type(node.value) in (int, float):
        return sign * node.value
    return None


def check(text: str, dim: int) -> ast.Expression:
    """Parse ``text``; raise FormulaError with a one-line reason if it is not an allowed formula."""
    if not isinstance(text, str):
        raise FormulaError("a formula must be a string")
    text = text.strip()
    if not text:
        raise FormulaError("empty formula")
    if len(text) > MAX_LENGTH:
        raise FormulaError(f"longer than {MAX_LENGTH} characters ({len(text):,})")
    try:
        with warnings.catch_warnings():  # "invalid decimal literal" and the like: the error says enough
            warnings.simplefilter("ignore")
            tree = ast.parse(text, mode="eval")
    except SyntaxError as exc:
        raise FormulaError(f"not a formula ({exc.msg})") from None
    except (ValueError, RecursionError, MemoryError):
        raise FormulaError("not a formula (nested too deeply or too long to parse)") from None
    names = set(COORDS[:dim]) | set(CONSTANTS)
    stack: list[tuple[ast.AST, int]] = [(tree.body, 1)]
    count = 0
    while stack:  # iterative: the tree may be deeper than the recursion limit
        node, depth = stack.pop()
        count += 1
        if count > MAX_NODES:
            raise FormulaError(f"more than {MAX_NODES} terms")
        if depth > MAX_DEPTH:
            raise FormulaError(f"nested more than {MAX_DEPTH} levels deep")
        children = _check_node(node, names)
        stack.extend((c, depth + 1) for c in children)
    return tree


def _check_node(node: ast.AST, names: set[str]) -> list[ast.AST]:
    """Refuse a node that is not allowed; return the children to check."""
    if type(node) in _REFUSED:
        raise FormulaError(_REFUSED[type(node)])
    if isinstance(node, ast.Constant):
        v = node.value
        if type(v) not in (int, float):
            raise FormulaError(f"only numbers are allowed as constants, got {v!r}"[:100])
        if type(v) is int and abs(v) > MAX_INTEGER:
            raise FormulaError(f"integer literal larger than {MAX_INTEGER:.0e}; write it as a float (1e20)")
        if type(v) is float and not np.isfinite(v):
            raise FormulaError("a number in the formula is not finite (too large for float64)")
        return []
    if isinstance(node, ast.Name):
        if node.id in FUNCTIONS:
            raise FormulaError(f"'{node.id}' is a function: call it, e.g. {node.id}(x)")
        if node.id not in names:
            raise FormulaError(f"unknown name '{node.id}'; allowed: {', '.join(sorted(names))}")
        return []
    if isinstance(node, ast.UnaryOp):
        if type(node.op) not in _UNARY:
            raise FormulaError(f"'{type(node.op).__name__}' is not allowed in a formula")
        return [node.operand]
    if isinstance(node, ast.BinOp):
        if type(node.op) not in _BINOPS:
            raise FormulaError(f"'{type(node.op).__name__}' is not allowed in a formula")
        if isinstance(node.op, ast.Pow):
            exponent = _number(node.right)
            if exponent is not None and abs(exponent) > MAX_EXPONENT:
                raise FormulaError(f"exponent {exponent:g} is larger than {MAX_EXPONENT} in size")
        return [node.left, node.right]
    if isinstance(node, ast.Compare):
        if len(node.ops) != 1:
            raise FormulaError("chained comparisons (a < x < b) are not allowed; combine single comparisons, "
                               "e.g. (a < x) * (x < b)")
        if type(node.ops[0]) not in _COMPARE:
            raise FormulaError(f"'{type(node.ops[0]).__name__}' is not allowed in a formula")
        return [node.left, node.comparators[0]]
    if isinstance(node, ast.Call):
        if not isinstance(node.func, ast.Name) or node.func.id not in FUNCTIONS:
            raise FormulaError(f"unknown function; allowed: {', '.join(sorted(FUNCTIONS))}")
        if node.keywords:
            raise FormulaError(_REFUSED[ast.keyword])
        name, arity = node.func.id, FUNCTIONS[node.func.id][1]
        for a in node.args:
            if isinstance(a, ast.Starred):
                raise FormulaError(_REFUSED[ast.Starred])
        if len(node.args) != arity:
            raise FormulaError(f"{name}() takes {arity} argument{'s' if arity > 1 else ''}, got {len(node.args)}")
        return list(node.args)
    raise FormulaError(f"'{type(node).__name__}' is not allowed in a formula")


def _evaluate(node: ast.AST, env: dict):
    """The value of a checked node: a float64 scalar or an array over the particles."""
    if isinstance(node, ast.Constant):
        return np.float64(node.value)
    if isinstance(node, ast.Name):
        return env[node.id]
    if isinstance(node, ast.UnaryOp):
        return _UNARY[type(node.op)](_evaluate(node.operand, env))
    if isinstance(node, ast.BinOp):
        return _BINOPS[type(node.op)](_evaluate(node.left, env), _evaluate(node.right, env))
    if isinstance(node, ast.Compare):
        holds = _COMPARE[type(node.ops[0])](_evaluate(node.left, env), _evaluate(node.comparators[0], env))
        return np.where(holds, 1.0, 0.0)
    if isinstance(node, ast.Call):
        return FUNCTIONS[node.func.id][0](*(_evaluate(a, env) for a in node.args))
    raise FormulaError(f"'{type(node).__name__}' is not allowed in a formula")  # check() refused it already


def compile_formula(text: str, dim: int) -> Callable[[np.ndarray], np.ndarray]:
    """A function of positions (N, dim) returning the formula's value per particle
    (a new float64 array; the positions are read, never written)."""
    tree = check(text, dim)

    def evaluate(x: np.ndarray) -> np.ndarray:
        env = {**CONSTANTS}
        for k in range(dim):
            env[COORDS[k]] = np.array(x[:, k], dtype=np.float64)  # a copy
        try:
            with np.errstate(all="ignore"):
                value = _evaluate(tree.body, env)
                return np.array(np.broadcast_to(np.asarray(value, dtype=np.float64), (x.shape[0],)))
        except FormulaError:
            raise
        except MemoryError:
            raise FormulaError(f"needs more memory than is available for {x.shape[0]:,} particles") from None
        except (ArithmeticError, ValueError, TypeError, RecursionError) as exc:
            raise FormulaError(f"cannot be evaluated ({type(exc).__name__}: {' '.join(str(exc).split())[:80]})") \
                from None

    return evaluate

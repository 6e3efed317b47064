"""Safe expressions for dynamics in scenario files: ``"x*exp(-1.5*x)"``, ``"0.01*sin(t)"``.

An expression is parsed with ``ast`` and checked against an allow-list of node types, names and
functions before anything is evaluated, so a shared file cannot run code: no attribute access, no
subscripts, no lambdas, no comprehensions, no strings, no keyword arguments, nothing but numbers,
the variables (x, v or t), named parameters, arithmetic and the functions below. The accepted
expression is written out as the source of a small NumPy function, which numba compiles (and
mascot caches on disk like any portable plant function).
"""

from __future__ import annotations

import ast
import difflib
import unicodedata
from collections.abc import Mapping

import numpy as np

__all__ = ["Expression", "ExpressionError", "compile_expression", "FUNCTIONS", "MAX_LENGTH"]

MAX_LENGTH = 500
MAX_NODES = 300
FUNCTIONS = {
    "sin": "np.sin",
    "cos": "np.cos",
    "tan": "np.tan",
    "arcsin": "np.arcsin",
    "arccos": "np.arccos",
    "arctan": "np.arctan",
    "sinh": "np.sinh",
    "cosh": "np.cosh",
    "tanh": "np.tanh",
    "exp": "np.exp",
    "log": "np.log",
    "sqrt": "np.sqrt",
    "abs": "np.abs",
    "sign": "np.sign",
    "minimum": "np.minimum",
    "maximum": "np.maximum",
}
CONSTANTS = {"pi": np.pi, "e": np.e}
_BINARY = (ast.Add, ast.Sub, ast.Mult, ast.Div, ast.Pow, ast.Mod)
_UNARY = (ast.UAdd, ast.USub)


class ExpressionError(ValueError):
    """An expression that is not allowed or does not parse; the message says why."""


class Expression:
    """A checked expression compiled to a NumPy function of ``variables``.

    Call it like the function it stands for (``f(x, v)`` or ``delta(t)``); ``text`` is what was
    written, ``source`` the generated function's source, ``__mascot_source__`` lets the simulator
    cache its compiled form on disk.
    """

    def __init__(self, text: str, variables: tuple[str, ...], func, source: str, body: str | None = None):
        self.text = text
        self.body = body
        self.variables = variables
        self._func = func
        self.source = source
        self.__mascot_source__ = source
        self.__name__ = "expression"

    def __call__(self, *args):
        return self._func(*args)

    @property
    def py_func(self):
        """The generated Python function."""
        return self._func

    def __repr__(self) -> str:
        return f"Expression({self.text!r}, variables={self.variables})"


def _suggest(name: str, options) -> str:
    close = difflib.get_close_matches(name, list(options), n=1)
    return f"; did you mean {close[0]!r}?" if close else ""


class _Checker(ast.NodeVisitor):
    def __init__(self, allowed_names: set[str]):
        self.allowed = allowed_names
        self.count = 0

    def generic_visit(self, node):
        self.count += 1
        if self.count > MAX_NODES:
            raise ExpressionError(f"too complex (more than {MAX_NODES} parts)")
        if isinstance(node, ast.Expression):
            return self.visit(node.body)
        if isinstance(node, ast.BinOp):
            if not isinstance(node.op, _BINARY):
                raise ExpressionError(f"operator {type(node.op).__name__} is not allowed")
            self.visit(node.left)
            return self.visit(node.right)
        if isinstance(node, ast.UnaryOp):
            if not isinstance(node.op, _UNARY):
                raise ExpressionError(f"operator {type(node.op).__name__} is not allowed")
            return self.visit(node.operand)
        if isinstance(node, ast.Constant):
            if isinstance(node.value, bool) or not isinstance(node.value, int | float):
                raise ExpressionError(f"only numbers are allowed as constants, got {node.value!r}")
            return None
        if isinstance(node, ast.Name):
            if node.id not in self.allowed and node.id not in CONSTANTS:
                options = sorted(self.allowed | set(CONSTANTS) | set(FUNCTIONS))
                raise ExpressionError(
                    f"unknown name {node.id!r}{_suggest(node.id, options)} "
                    f"(allowed names: {', '.join(sorted(self.allowed | set(CONSTANTS)))})"
                )
            return None
        if isinstance(node, ast.Call):
            if not isinstance(node.func, ast.Name) or node.func.id not in FUNCTIONS:
                what = node.func.id if isinstance(node.func, ast.Name) else ast.unparse(node.func)
                raise ExpressionError(
                    f"function {what!r} is not allowed{_suggest(what, FUNCTIONS)} (allowed: {', '.join(FUNCTIONS)})"
                )
            if node.keywords:
                raise ExpressionError("keyword arguments are not allowed")
            wanted = 2 if node.func.id in ("minimum", "maximum") else 1
            if len(node.args) != wanted:
                raise ExpressionError(f"{node.func.id} takes {wanted} argument(s), got {len(node.args)}")
            for arg in node.args:
                self.visit(arg)
            return None
        if isinstance(node, ast.Attribute):
            raise ExpressionError("attribute access is not allowed")
        if isinstance(node, ast.Subscript):
            raise ExpressionError("subscripts are not allowed")
        if isinstance(node, ast.Lambda):
            raise ExpressionError("lambdas are not allowed")
        raise ExpressionError(f"{type(node).__name__} is not allowed in an expression")


class _Rewriter(ast.NodeTransformer):
    """Functions to np.*, constants and scalar parameters to numbers, per-agent ones to arrays."""

    def __init__(self, parameters: Mapping[str, object], agent: int | None, variables: tuple[str, ...]):
        self.parameters = parameters
        self.agent = agent
        self.variables = variables

    def visit_Call(self, node):
        node.args = [self.visit(a) for a in node.args]
        node.func = ast.parse(FUNCTIONS[node.func.id], mode="eval").body
        return node

    def visit_Constant(self, node):
        # Floats only: an integer power such as 9**9**9 would otherwise be computed exactly.
        return ast.Constant(float(node.value))

    def visit_BinOp(self, node):
        # A small integer exponent stays an integer (v**3 is then computed as NumPy computes it).
        exponent = node.right
        if (
            isinstance(node.op, ast.Pow)
            and isinstance(exponent, ast.Constant)
            and type(exponent.value) is int
            and abs(exponent.value) <= 64
        ):
            node.left = self.visit(node.left)
            return node
        return self.generic_visit(node)

    def visit_Name(self, node):
        if node.id in CONSTANTS:
            return ast.Constant(float(CONSTANTS[node.id]))
        if node.id in self.parameters:
            value = self.parameters[node.id]
            if np.ndim(value) == 0:
                return ast.Constant(float(value))
            values = [float(v) for v in np.asarray(value)]
            if self.agent is not None:
                return ast.Constant(values[self.agent])
            return ast.parse(f"np.array({values!r})", mode="eval").body
        if self.agent is not None and node.id in ("x", "v"):
            return ast.Subscript(ast.Name(node.id, ast.Load()), ast.Constant(self.agent), ast.Load())
        return node


def _check(text, variables, parameters) -> ast.Expression:
    if not isinstance(text, str):
        raise ExpressionError(f"expected an expression string, got {type(text).__name__}")
    if len(text) > MAX_LENGTH:
        raise ExpressionError(f"longer than {MAX_LENGTH} characters ({len(text)})")
    try:
        tree = ast.parse(text.strip(), mode="eval")
    except SyntaxError as exc:
        raise ExpressionError(f"syntax error in {text!r}: {exc.msg}") from None
    _Checker(set(variables) | set(parameters)).visit(tree)
    return tree


def compile_expression(
    text, variables: tuple[str, ...], parameters: Mapping[str, object] | None = None, *, n: int | None = None
) -> Expression:
    """Check ``text`` (a string, or a list of one string per agent) and compile it.

    Parameters
    ----------
    text : str or list of str
        The expression; a list gives one expression per agent (requires ``n``).
    variables : tuple of str
        The function's arguments, ``("x", "v")`` or ``("t",)``.
    parameters : mapping, optional
        Named parameters: numbers, or one number per agent.
    n : int, optional
        Number of agents (for per-agent parameters and per-agent expression lists).

    Raises
    ------
    ExpressionError
        With the reason, before anything is evaluated.
    """
    parameters = dict(parameters or {})
    for name in parameters:
        if name in variables or name in FUNCTIONS or name in CONSTANTS or not name.isidentifier():
            raise ExpressionError(f"parameter name {name!r} is reserved or not a name")
        # Python reads identifiers in NFKC form: a parameter "𝐱" would be the variable x in the text.
        if unicodedata.normalize("NFKC", name) != name:
            normal = unicodedata.normalize("NFKC", name)
            raise ExpressionError(f"parameter name {name!r} is read by Python as {normal!r}; use {normal!r} itself")
    args = ", ".join(variables)
    if isinstance(text, list):
        if n is None or len(text) != n:
            raise ExpressionError(f"expected one expression per agent ({n}), got {len(text)}")
        if variables == ("t",):
            raise ExpressionError("a per-agent list is only for f and g; use a per-agent parameter in t")
        lines = [f"def expression({args}):", "    out = np.empty(x.size)"]
        for i, item in enumerate(text):
            try:
                tree = _check(item, variables, parameters)
            except ExpressionError as exc:
                raise ExpressionError(f"[{i}]: {exc}") from None
            body = ast.unparse(_Rewriter(parameters, i, variables).visit(tree).body)
            lines.append(f"    out[{i}] = {body}")
        lines.append("    return out")
        source = "\n".join(lines) + "\n"
        shown = " | ".join(text)
    else:
        tree = _check(text, variables, parameters)
        body = ast.unparse(_Rewriter(parameters, None, variables).visit(tree).body)
        source = f"def expression({args}):\n    return {body}\n"
        shown = text
    namespace = {"np": np}
    exec(compile(source, "<mascot expression>", "exec"), namespace)
    return Expression(
        shown, tuple(variables), namespace["expression"], source, None if isinstance(text, list) else body
    )

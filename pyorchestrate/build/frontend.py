"""Modelica front end: parse a package tree with pymoca, check the supported subset, flatten one model.

Errors name the file, line and construct (pymoca itself reports no line once past the parser, so the
subset check below runs on the source text first and catches what pymoca would mis-translate or reject).
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path

import pymoca.ast as ast
import pymoca.parser
import pymoca.tree
from pymoca.backends.casadi.api import generate_model

from pyorchestrate.build import patches
from pyorchestrate.errors import BuildError

CLASS_KEYWORDS = {"model", "block", "function", "package", "record", "connector", "class", "type"}
# builtins pymoca 0.12 cannot translate (see docs/build.md for the supported subset)
UNSUPPORTED_CALLS = {
    "pre": "pre() needs events (when/pre/reinit are not supported)",
    "reinit": "reinit() needs events (when/pre/reinit are not supported)",
    "edge": "edge() needs events",
    "change": "change() needs events",
    "sample": "sample() needs events",
    "delay": "delay() is not supported",
    "cross": "builtin cross() is not supported; write the components",
    "outerProduct": "builtin outerProduct() is not supported; write it row by row",
    "matrix": "builtin matrix() is not supported",
    "skew": "builtin skew() is not supported",
    "cat": "cat() of parameters is not supported; assign slices of an algebraic array",
}

_TOKEN = re.compile(
    r'(?P<str>"(?:[^"\\]|\\.)*")|(?P<id>[A-Za-z_][A-Za-z0-9_]*(?:\.[A-Za-z_][A-Za-z0-9_]*)*)'
    r"|(?P<num>\d+(?:\.\d*)?(?:[eE][+-]?\d+)?)|(?P<op>[^\sA-Za-z0-9_\"])"
)


@dataclass
class Token:
    kind: str
    text: str
    line: int


@dataclass
class SourceFile:
    """One .mo file: the classes it defines and the identifiers it uses (for incremental builds)."""

    path: Path
    text: str
    tokens: list[Token]
    within: str
    defines: list[str] = field(default_factory=list)  # fully qualified top-level class names

    @property
    def identifiers(self) -> set[str]:
        names: set[str] = set()
        for t in self.tokens:
            if t.kind == "id":
                names.add(t.text)
                names.update(t.text.split("."))
        return names


def _strip_comments(text: str) -> str:
    """Blank out comments but keep newlines, so token line numbers stay right."""

    def blank(m: re.Match) -> str:
        s = m.group(0)
        if s.startswith('"'):
            return s
        return re.sub(r"[^\n]", " ", s)

    return re.sub(r'"(?:[^"\\]|\\.)*"|//[^\n]*|/\*.*?\*/', blank, text, flags=re.S)


def tokenize(text: str) -> list[Token]:
    tokens = []
    line = 1
    pos = 0
    clean = _strip_comments(text)
    for m in _TOKEN.finditer(clean):
        line += clean.count("\n", pos, m.start())
        pos = m.start()
        kind = m.lastgroup or "op"
        tokens.append(Token(kind, m.group(0), line))
    return tokens


def read_source(path: Path) -> SourceFile:
    text = path.read_text(encoding="utf-8")
    tokens = tokenize(text)
    within = ""
    if tokens and tokens[0].text == "within":
        within = tokens[1].text if len(tokens) > 1 and tokens[1].kind == "id" else ""
    src = SourceFile(path=path, text=text, tokens=tokens, within=within)
    depth = 0
    for i, t in enumerate(tokens):
        if t.kind != "id":
            continue
        if t.text in CLASS_KEYWORDS and (i == 0 or tokens[i - 1].text != "end"):
            if i + 1 < len(tokens) and tokens[i + 1].kind == "id":
                short = i + 2 < len(tokens) and tokens[i + 2].text == "="
                if depth == 0:
                    src.defines.append(f"{within}.{tokens[i + 1].text}".strip("."))
                if not short:
                    depth += 1
        elif t.text == "end" and i + 1 < len(tokens) and tokens[i + 1].kind == "id":
            if tokens[i + 1].text not in {"for", "if", "when", "while"}:
                depth -= 1
    return src


def check_subset(src: SourceFile, class_kinds: dict[str, str]) -> None:
    """Raise BuildError at the first construct outside the subset pymoca + this converter translate."""
    toks = src.tokens
    stack: list[str] = []  # kinds of the enclosing classes
    section = ""  # 'equation', 'algorithm', ''
    for_depth = 0
    paren = 0

    def fail(t: Token, construct: str, why: str) -> None:
        raise BuildError(f"{src.path}:{t.line}: unsupported construct '{construct}': {why}")

    for i, t in enumerate(toks):
        prev = toks[i - 1].text if i else ""
        nxt = toks[i + 1].text if i + 1 < len(toks) else ""
        if t.text == "(":
            paren += 1
        elif t.text == ")":
            paren -= 1
        if t.kind != "id":
            continue
        word = t.text
        in_function = bool(stack) and stack[-1] == "function"
        if word in CLASS_KEYWORDS and prev != "end" and toks[i + 1].kind == "id":
            if not (i + 2 < len(toks) and toks[i + 2].text == "="):
                stack.append(word)
                section = ""
            continue
        if word == "end" and i + 1 < len(toks):
            if nxt == "for":
                for_depth -= 1
            elif toks[i + 1].kind == "id" and nxt not in {"if", "when", "while"} and stack:
                stack.pop()
                section = ""
            continue
        if word in {"equation", "algorithm"}:
            if prev == "initial":
                fail(
                    t, f"initial {word}", "initial sections are ignored by pymoca; use start/fixed attributes"
                )
            section = word
            if word == "algorithm" and not in_function:
                fail(t, "algorithm", "algorithm sections are supported inside functions only")
            continue
        if in_function:
            continue
        if word == "when":
            fail(t, "when", "when-equations (events) are not supported; use smooth expressions")
        if word in UNSUPPORTED_CALLS and nxt == "(":
            fail(t, word + "()", UNSUPPORTED_CALLS[word])
        if word == "for" and prev != "end":
            if paren > 0:
                fail(t, "for (reduction)", "reductions and array comprehensions are not supported")
            if section == "equation":
                for_depth += 1
                if for_depth > 1:
                    fail(t, "nested for", "nested for-loops are not supported; use one loop with slices")
                j = i + 1
                body = []
                while j < len(toks) and toks[j].text != "loop":
                    body.append(toks[j].text)
                    j += 1
                rng = " ".join(body)
                parts = rng.split(" in ", 1)[-1].split(":")
                if len(parts) == 3 and parts[1].strip().startswith("-"):
                    fail(t, "for ... in a:-s:b", "reverse ranges are not supported")
        # component arrays of models/blocks/connectors: `Type name[...]`
        if (
            section == ""
            and class_kinds.get(word.split(".")[-1]) in {"model", "block", "connector"}
            and toks[i + 1].kind == "id"
            and i + 2 < len(toks)
            and toks[i + 2].text == "["
            and prev not in CLASS_KEYWORDS | {"extends", "end"}
        ):
            fail(t, f"{word} {nxt}[...]", "arrays of components are not supported; declare them one by one")


def find_sources(root: Path) -> list[SourceFile]:
    files = sorted(p for p in root.rglob("*.mo"))
    if not files:
        raise BuildError(f"{root}: no .mo files found")
    return [read_source(p) for p in files]


def class_kinds(sources: list[SourceFile]) -> dict[str, str]:
    kinds: dict[str, str] = {}
    for src in sources:
        toks = src.tokens
        for i, t in enumerate(toks[:-1]):
            if (
                t.text in CLASS_KEYWORDS
                and (i == 0 or toks[i - 1].text != "end")
                and toks[i + 1].kind == "id"
            ):
                kinds.setdefault(toks[i + 1].text, t.text)
    return kinds


def dependencies(sources: list[SourceFile], model_name: str) -> list[SourceFile]:
    """The files a model may depend on: its own, the package files above it, and every file defining a
    class it names, transitively (an over-approximation from identifiers, good for incremental builds)."""
    by_short: dict[str, list[SourceFile]] = {}
    for s in sources:
        for full in s.defines:
            by_short.setdefault(full.split(".")[-1], []).append(s)
    parts = model_name.split(".")
    todo = [s for s in sources for full in s.defines if full == model_name]
    if not todo:
        raise BuildError(f"model '{model_name}' is not defined in any .mo file")
    # enclosing packages (package.mo of each level)
    for k in range(1, len(parts)):
        todo += [s for s in sources for full in s.defines if full == ".".join(parts[:k])]
    seen: dict[Path, SourceFile] = {}
    while todo:
        s = todo.pop()
        if s.path in seen:
            continue
        seen[s.path] = s
        for name in s.identifiers:
            todo += [d for d in by_short.get(name, []) if d.path not in seen]
    return sorted(seen.values(), key=lambda s: str(s.path))


def parse_tree(sources: list[SourceFile]) -> ast.Tree:
    """Parse every file into one pymoca tree (a syntax error names its file and line)."""
    tree = None
    for src in sources:
        try:
            t = pymoca.parser.parse(src.text)
        except pymoca.parser.ModelicaSyntaxError as exc:
            info = exc.args[1] if len(exc.args) > 1 else None
            line = info[1] if isinstance(info, tuple) and len(info) > 1 else "?"
            raise BuildError(f"{src.path}:{line}: Modelica syntax error: {exc.args[0]}") from None
        if t is None:
            raise BuildError(f"{src.path}: could not be parsed")
        if tree is None:
            tree = t
        else:
            tree.extend(t)
    assert tree is not None
    return tree


@dataclass
class FlatModel:
    """A pymoca CasADi model plus what the FMU's modelDescription needs from the source."""

    name: str
    description: str
    model: object
    comments: dict[str, str]
    causality: dict[str, list[str]]


def load_model(sources: list[SourceFile], model_name: str) -> FlatModel:
    patches.apply()
    kinds = class_kinds(sources)
    for src in sources:
        check_subset(src, kinds)
    tree = parse_tree(sources)
    where = ", ".join(str(s.path) for s in sources if model_name in s.defines)
    try:
        flat = pymoca.tree.flatten(tree, ast.ComponentRef.from_string(model_name))
        cls = list(flat.classes.values())[-1]
        comments = {name: (sym.comment or "") for name, sym in cls.symbols.items()}
        prefixes = {name: list(sym.prefixes) for name, sym in cls.symbols.items()}
        model = generate_model(tree, model_name, {"check_balanced": True})
    except BuildError:
        raise
    except Exception as exc:  # pymoca/casadi raise bare Exceptions with little context
        msg = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise BuildError(
            f"{where}: model {model_name}: pymoca could not translate it ({type(exc).__name__}: {msg[:200]})"
        ) from exc
    desc = ""
    for src in sources:
        if model_name in src.defines:
            m = re.search(
                r"\b(?:model|block)\s+" + re.escape(model_name.split(".")[-1]) + r'\s+"([^"]*)"', src.text
            )
            desc = m.group(1) if m else ""
    return FlatModel(model_name, desc, model, comments, prefixes)

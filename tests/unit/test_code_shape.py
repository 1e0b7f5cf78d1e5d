"""The code's shape, checked: short functions and classes, and each vocabulary word in one module.

Issue 11's rules for the next engineer: no function longer than about 60 lines and no class
longer than about 250 in shared/ or services/; each word of ``pushlab.vocabulary`` (a strategy,
a strategy set, a Fig. 1 region, a push level, a clock) written as a string literal in that
module only, so code names the member instead.
"""

from __future__ import annotations

import ast
import functools
from collections import defaultdict
from pathlib import Path

import pytest

from pushlab.vocabulary import Clock, PushLevel, Region, StrategySet

ROOT = Path(__file__).resolve().parents[2]
SOURCES = sorted(p for d in ("shared", "services") for p in (ROOT / d).rglob("*.py"))
MAX_FUNCTION_LINES = 60
MAX_CLASS_LINES = 250
#: Words that are only ever vocabulary (``"left"`` or ``"step"`` also name legs and timelines).
WORDS = {str(w) for w in (*StrategySet, *Region, *PushLevel, *Clock)} - {"none", "ankle"}


@functools.cache
def _trees() -> tuple[tuple[Path, ast.Module], ...]:
    """Every source, parsed once for the whole module."""
    return tuple((path.relative_to(ROOT), ast.parse(path.read_text(), str(path))) for path in SOURCES)


@functools.cache
def _string_literals() -> dict[str, frozenset[str]]:
    """Each string literal written in the sources -> the modules that write it."""
    where: dict[str, set[str]] = defaultdict(set)
    for rel, tree in _trees():
        for node in ast.walk(tree):
            if isinstance(node, ast.Constant) and isinstance(node.value, str):
                where[node.value].add(str(rel))
    return {value: frozenset(modules) for value, modules in where.items()}


def _spans(kind):
    for rel, tree in _trees():
        for node in ast.walk(tree):
            if isinstance(node, kind):
                yield f"{rel}:{node.lineno} {node.name}", node.end_lineno - node.lineno + 1


def test_sources_were_found():
    assert len(SOURCES) > 50


def test_no_function_is_longer_than_sixty_lines():
    long = [(name, n) for name, n in _spans((ast.FunctionDef, ast.AsyncFunctionDef)) if n > MAX_FUNCTION_LINES]
    assert long == []


def test_no_class_is_longer_than_two_hundred_fifty_lines():
    long = [(name, n) for name, n in _spans(ast.ClassDef) if n > MAX_CLASS_LINES]
    assert long == []


@pytest.mark.parametrize("word", sorted(WORDS))
def test_each_vocabulary_word_is_written_in_one_module(word):
    assert _string_literals().get(word) == {"shared/pushlab/vocabulary.py"}

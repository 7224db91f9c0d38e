"""The text prompt beside a video (prompt.txt): the object categories a person would type.

    knife. avocado. hand. table.

Categories are separated by '.', ',', ';' or new lines (the Grounding DINO convention). Perception
looks for exactly these; the categories it can know are VOCABULARY, the kinds the corpus's object
generators make (psag.corpus.objects.KINDS) and the hand. A prompt must name at least one known
category; a user's must name the hand too, since the PSAG is rooted at the hand.
"""
from __future__ import annotations

import pathlib
import re

from psag.contracts import write_text
from psag.corpus.errors import CorpusError

PROMPT_FILE = "prompt.txt"
HAND = "hand"
SUPPORT = "table"   # the work surface: the graph stage anchors the perceived world on its plane
# psag.corpus.objects.KINDS and the hand (a test keeps the two equal); spelled out so that reading a
# prompt does not import the renderer's geometry
VOCABULARY = ("apple", "avocado", "banana", "board", "bottle", "carton", "cucumber", "cup", "dough", "hand",
              "knife", "liquid", "mug", "pit", "pizza", "rolling_pin", "slicer", "table", "tomato")


def parse_prompt(prompt: str) -> tuple[str, ...]:
    """'board. cucumber. hand.' -> ('board', 'cucumber', 'hand'): lower case, each once, in order."""
    labels = []
    for part in re.split(r"[.,;\n]", prompt):
        p = " ".join(part.strip().lower().split())
        if p and p not in labels:
            labels.append(p)
    return tuple(labels)


def check_prompt(prompt: str, where: str, need_hand: bool = True) -> tuple[str, ...]:
    """The prompt's categories, or a CorpusError naming `where` when none is known (or the hand is
    missing). Unknown words are refused too: a perception model would silently find nothing."""
    labels = parse_prompt(prompt)
    if not labels:
        raise CorpusError(f"{where}: the prompt {prompt!r} names no object category")
    unknown = [lab for lab in labels if lab not in VOCABULARY]
    if len(unknown) == len(labels):
        raise CorpusError(f"{where}: the prompt {prompt!r} names no known category "
                          f"(known: {', '.join(VOCABULARY)})")
    if unknown:
        raise CorpusError(f"{where}: the prompt names unknown categories {unknown} (known: {', '.join(VOCABULARY)})")
    if need_hand and HAND not in labels:
        raise CorpusError(f"{where}: the prompt {prompt!r} does not name the {HAND!r}; the PSAG is rooted at the "
                          "hand that acts, so perception must find it")
    return labels


def format_prompt(labels) -> str:
    return " ".join(f"{lab}." for lab in labels)


def read_prompt(path: str | pathlib.Path) -> str:
    """The prompt text of a prompt file (a missing or unreadable file is a CorpusError naming it)."""
    path = pathlib.Path(path)
    if not path.is_file():
        raise CorpusError(f"{path}: no prompt file (the object categories to look for, e.g. 'knife. avocado. hand.')")
    try:
        return path.read_text().strip()
    except (OSError, UnicodeDecodeError) as exc:
        raise CorpusError(f"{path}: not a readable text file ({exc})") from None


def write_prompt(path: str | pathlib.Path, labels) -> pathlib.Path:
    path = pathlib.Path(path)
    write_text(path, format_prompt(labels) + "\n")
    return path

"""``lwa4 --help`` and every subcommand's help are plain text: no reStructuredText markup."""

import argparse
import re

from lwa4_posture_control.app.cli import build_parser

# ``literal``, :role:`x`, `link`_, **bold**, .. directive::
MARKUP = re.compile(r"``|:[a-z]+:`|`_|\*\*|^\s*\.\. ", re.MULTILINE)


def _help_texts():
    parser = build_parser()
    texts = {"lwa4": parser.format_help()}
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for name, sub in action.choices.items():
                texts[f"lwa4 {name}"] = sub.format_help()
    return texts


def test_help_has_no_restructuredtext_markup():
    texts = _help_texts()
    assert {"lwa4 experiment", "lwa4 demo", "lwa4 analyze"} <= set(texts)
    for name, text in texts.items():
        found = [line for line in text.splitlines() if MARKUP.search(line)]
        assert not found, f"{name} --help shows markup: {found}"


def test_markup_pattern_catches_what_it_should():
    for marked in ("the ``lwa4`` command", "see :ref:`x`", "**bold**", "  .. note::"):
        assert MARKUP.search(marked), marked
    assert not MARKUP.search("run 1/2 minimize_force: 5.0 / 20.0 s, uᵀJJᵀu, NODE.PARAM=VALUE")

# SPDX-License-Identifier: Apache-2.0
"""The workspace's Markdown pages as the documentation tests read them: pages, blocks, links."""
from pathlib import Path
import re
from typing import List, NamedTuple

WORKSPACE = Path(__file__).resolve().parents[3]
README = WORKSPACE / 'README.md'

# A fenced block: its opening fence (``` or ~~~, with an optional language) up to the same fence.
FENCE = re.compile(r'^(?P<fence>```|~~~)(?P<lang>[\w+-]*)[^\n]*\n(?P<body>.*?)^(?P=fence)[ \t]*$',
                   re.MULTILINE | re.DOTALL)


def pages() -> List[Path]:
    """Return README.md, the other pages at the top and every page of docs/."""
    return [README, WORKSPACE / 'BENCHMARKS.md', WORKSPACE / 'CHANGELOG.md',
            *sorted((WORKSPACE / 'docs').glob('*.md'))]


def without_code_blocks(text: str) -> str:
    """Return ``text`` with its fenced blocks blanked (a ``#`` line in a block is no heading)."""
    return FENCE.sub(lambda m: '\n' * m.group(0).count('\n'), text)


def without_code(text: str) -> str:
    """Return ``text`` with fenced blocks and code spans blanked (a link in code is no link)."""
    text = without_code_blocks(text)
    # a code span may wrap onto the next line, not across a paragraph
    return re.sub(r'(`+)(?:(?!\1)[^\n]|\n(?!\n))+?\1',
                  lambda m: re.sub(r'[^\n]', ' ', m.group(0)), text)


class Link(NamedTuple):
    """A relative link of a page: where it points, and the anchor (empty for none)."""

    page: Path
    line: int
    target: str
    anchor: str


def relative_links(path: Path) -> List[Link]:
    """Return the links and images of ``path`` that point inside the repository."""
    text = without_code(path.read_text())
    links = []
    for match in re.finditer(r'!?\[[^\]]*\]\(\s*<?([^)\s>]*)>?(?:\s+"[^"]*")?\s*\)', text):
        target = match.group(1)
        if re.match(r'[a-z][a-z0-9+.-]*:', target):     # https:, mailto: ...: not ours to check
            continue
        target, _, anchor = target.partition('#')
        links.append(Link(path, text.count('\n', 0, match.start()) + 1, target, anchor))
    return links


def heading_anchors(path: Path) -> List[str]:
    """Return the anchors GitHub gives the headings of ``path``, in order (repeats numbered)."""
    anchors, seen = [], {}
    for match in re.finditer(r'^#{1,6}[ \t]+(.+?)[ \t#]*$', without_code_blocks(path.read_text()),
                             re.MULTILINE):
        title = re.sub(r'\[([^\]]*)\]\([^)]*\)', r'\1', match.group(1))   # a link: its text
        slug = re.sub(r'[^\w\- ]', '', title.lower()).replace(' ', '-')
        count = seen.get(slug, 0)
        seen[slug] = count + 1
        anchors.append(f'{slug}-{count}' if count else slug)
    return anchors

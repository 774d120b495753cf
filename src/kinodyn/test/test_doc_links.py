# SPDX-License-Identifier: Apache-2.0
"""Every relative link of the Markdown pages resolves: the file, and the anchor."""
from markdown_text import heading_anchors, Link, pages, relative_links, WORKSPACE
import pytest


def broken(link: Link) -> str:
    """Return why ``link`` does not resolve (empty when it does)."""
    path = (link.page.parent / link.target).resolve() if link.target else link.page
    if WORKSPACE.resolve() not in (path, *path.parents):
        return f'{link.target} is outside the repository'
    if not path.exists():
        return f'{link.target} does not exist'
    if link.anchor and (path.suffix != '.md' or link.anchor not in heading_anchors(path)):
        return f'{path.name} has no heading #{link.anchor}'
    return ''


@pytest.mark.parametrize('page', pages(), ids=lambda path: path.relative_to(WORKSPACE).as_posix())
def test_relative_links_resolve(page):
    links = relative_links(page)
    problems = [f'line {link.line}: {broken(link)}' for link in links if broken(link)]
    assert problems == []


def test_the_check_finds_what_is_broken(tmp_path):
    """A missing file, a missing anchor and a link out of the tree are found; code is no link."""
    page = WORKSPACE / 'docs' / 'cli.md'
    links = [Link(page, 1, 'robots.md', 'no-such-heading'), Link(page, 2, 'nothing.md', ''),
             Link(page, 3, '../../outside.md', ''), Link(page, 4, '', 'exit-codes'),
             Link(page, 5, 'robots.md', '1-the-rrp-arm')]
    assert [bool(broken(link)) for link in links] == [True, True, True, False, False]
    sample = tmp_path / 'sample.md'
    sample.write_text('# A `title`: here\n\n## A `title`: here\n\n[a](b.md#c) `[d](e.md)`\n'
                      '```\n[f](g.md)\n# not a heading\n```\n![h](i.png "t")\n'
                      '[j](https://example.com/k.md)\n')
    assert heading_anchors(sample) == ['a-title-here', 'a-title-here-1']
    assert [(link.target, link.anchor, link.line) for link in relative_links(sample)] == [
        ('b.md', 'c', 5), ('i.png', '', 10)]

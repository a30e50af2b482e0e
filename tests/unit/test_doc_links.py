"""Every relative link of the documentation resolves.

Checks README.md, docs/*.md and bench/README.md: each Markdown link ``[text](target)`` and image
``![alt](target)`` outside code must name a file or directory that exists, relative to the
directory of the Markdown file, and a ``#anchor`` into a Markdown file must match one of its
headings (GitHub's slugs). Links to http(s)://, mailto: and pure ``#anchor`` links are skipped.
Pure text processing: no ROS, no processes.
"""
from __future__ import annotations

import os
import re
from pathlib import Path
from urllib.parse import unquote

import pytest

REPO = Path(__file__).resolve().parents[2]
DOCS = sorted([REPO / 'README.md', REPO / 'bench' / 'README.md', *(REPO / 'docs').glob('*.md')])

FENCE = re.compile(r'^ {0,3}(`{3,}|~{3,})')
CODE_SPAN = re.compile(r'(`+)(?:(?!\1).)+?\1')
# [text](target "title") and ![alt](target); text may hold one level of brackets (an image in a link)
LINK = re.compile(r'!?\[(?:[^\[\]]|\[[^\[\]]*\])*\]\(\s*(<[^>]*>|[^\s()]*(?:\([^\s()]*\)[^\s()]*)*)(?:\s+"[^"]*")?\s*\)')
REFERENCE = re.compile(r'^ {0,3}\[[^\]]+\]:\s*(\S+)')
HEADING = re.compile(r'^ {0,3}(#{1,6})\s+(.*?)\s*#*\s*$')
SKIP = ('http://', 'https://', 'mailto:')


def prose_lines(text: str, blank_code: bool = True):
    """(line number, line) outside fenced code blocks, with inline code spans blanked (blank_code)."""
    fence = None
    for number, line in enumerate(text.splitlines(), 1):
        match = FENCE.match(line)
        if match:
            marker = match.group(1)
            if fence is None:
                fence = marker
                continue
            if marker[0] == fence[0] and len(marker) >= len(fence):
                fence = None
                continue
        if fence is None:
            yield number, CODE_SPAN.sub(lambda m: ' ' * len(m.group(0)), line) if blank_code else line


def links(text: str) -> list[tuple[int, str]]:
    found = []
    for number, line in prose_lines(text):
        for match in LINK.finditer(line):
            found.append((number, match.group(1).strip('<>')))
        match = REFERENCE.match(line)
        if match:
            found.append((number, match.group(1).strip('<>')))
    return found


def slug(heading: str) -> str:
    """GitHub's anchor of a heading: markup removed, lowercase, punctuation except - and _
    dropped, spaces to -."""
    text = re.sub(r'!?\[([^\]]*)\]\([^)]*\)', r'\1', heading)  # a link keeps its text
    text = re.sub(r'<[^>]+>', '', text)  # inline HTML
    text = text.strip().lower()
    text = re.sub(r'[^\w\- ]', '', text)
    return text.replace(' ', '-')


def anchors(path: Path) -> set[str]:
    """Every heading anchor of a Markdown file, duplicates numbered as GitHub does (-1, -2, ...)."""
    seen: dict[str, int] = {}
    result = set()
    for _, line in prose_lines(path.read_text(encoding='utf-8'), blank_code=False):
        match = HEADING.match(line)
        if not match:
            continue
        base = slug(match.group(2))
        count = seen.get(base, 0)
        seen[base] = count + 1
        result.add(base if count == 0 else f'{base}-{count}')
    return result


def broken_links(path: Path, root: Path = REPO) -> list[str]:
    """'file:line: target (why)' for every relative link of path that does not resolve."""
    problems = []
    for number, target in links(path.read_text(encoding='utf-8')):
        if not target or target.lower().startswith(SKIP) or target.startswith('#'):
            continue
        file_part, _, anchor = target.partition('#')
        resolved = (path.parent / unquote(file_part)).resolve()
        where = f'{path.relative_to(root)}:{number}: {target}'
        if not resolved.exists():
            problems.append(f'{where} (no such file or directory: {resolved})')
        elif anchor and resolved.suffix == '.md' and resolved.is_file() and unquote(anchor) not in anchors(resolved):
            problems.append(f'{where} (no heading with anchor #{anchor} in {os.path.relpath(resolved, root)})')
    return problems


def test_the_documents_exist():
    names = {p.relative_to(REPO).as_posix() for p in DOCS}
    assert {'README.md', 'bench/README.md', 'docs/nodes.md', 'docs/setup.md'} <= names, names


@pytest.mark.parametrize('path', DOCS, ids=lambda p: p.relative_to(REPO).as_posix())
def test_relative_links_resolve(path):
    assert broken_links(path) == []


def test_the_checker_finds_broken_links(tmp_path):
    # the checker itself: a missing file, a missing anchor, and what must be skipped or accepted
    (tmp_path / 'img').mkdir()
    (tmp_path / 'img' / 'a.png').write_bytes(b'')
    (tmp_path / 'other.md').write_text('# Clock modes: fast, lockstep\n\n## The `recorder` (MCAP)\n\n## Dup\n\n## Dup\n')
    doc = tmp_path / 'doc.md'
    doc.write_text('\n'.join([
        '[ok](other.md#clock-modes-fast-lockstep) [ok](other.md#the-recorder-mcap) [ok](other.md#dup-1)',
        '![ok](img/a.png) [ok](img/) [ok](https://example.org/x) [ok](mailto:a@b.c) [ok](#anywhere)',
        '`[in code](missing-in-code.md)`',
        '```', '[in a fence](missing-in-fence.md)', '```',
        '[bad](missing.md) ![bad](img/missing.png) [bad](other.md#no-such-heading) [bad](other.md#dup-2)',
    ]))
    problems = broken_links(doc, root=tmp_path)
    assert [p.split(': ', 1)[1].split(' (')[0] for p in problems] == [
        'missing.md', 'img/missing.png', 'other.md#no-such-heading', 'other.md#dup-2'], problems
    assert all(p.startswith('doc.md:7: ') for p in problems), problems

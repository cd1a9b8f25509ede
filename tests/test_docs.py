"""The documents' relative links and anchors lead somewhere, and the README stays the users' front page."""
import os
import re
import subprocess

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
LINK = re.compile(r'!?\[[^\]]*\]\(([^)\s]+)(?:\s+"[^"]*")?\)')
HEADING = re.compile(r'^(#{1,6})\s+(.*?)\s*#*\s*$')


def markdown_files():
    out = subprocess.run(['git', 'ls-files', '*.md'], cwd=ROOT, check=True, capture_output=True, text=True)
    return [path for path in out.stdout.split() if os.path.exists(os.path.join(ROOT, path))]


def prose(text):
    """The lines outside fenced code blocks, with inline code spans blanked."""
    lines, fenced = [], False
    for line in text.splitlines():
        if line.lstrip().startswith('```'):
            fenced = not fenced
            continue
        lines.append('' if fenced else re.sub(r'`[^`]*`', '', line))
    return lines


def slug(heading):
    """GitHub's anchor for a heading: lower case, punctuation dropped, spaces as hyphens."""
    text = re.sub(r'`|\*\*|__', '', heading).strip().lower()
    text = re.sub(r'\[([^\]]*)\]\([^)]*\)', r'\1', text)
    text = re.sub(r'[^\w\- ]', '', text)
    return text.replace(' ', '-')


def anchors(path):
    seen, out = {}, set()
    for line in prose(open(path, encoding='utf-8').read()):
        match = HEADING.match(line)
        if not match:
            continue
        base = slug(match.group(2))
        count = seen.get(base, 0)
        seen[base] = count + 1
        out.add(base if count == 0 else '%s-%d' % (base, count))
    return out


def links(path):
    for number, line in enumerate(prose(open(path, encoding='utf-8').read()), 1):
        for match in LINK.finditer(line):
            yield number, match.group(1)


def broken_links(path, root=ROOT):
    """The relative links of ``path`` (relative to ``root``) to a missing file or a missing heading."""
    problems = []
    folder = os.path.dirname(os.path.join(root, path))
    for number, target in links(os.path.join(root, path)):
        if re.match(r'^[a-z][a-z0-9+.-]*:', target):  # http:, https:, mailto:
            continue
        file_part, _, anchor = target.partition('#')
        where = os.path.normpath(os.path.join(folder, file_part)) if file_part else os.path.join(root, path)
        if not os.path.exists(where):
            problems.append('%s:%d: %s: no such file' % (path, number, target))
        elif anchor and where.endswith('.md') and anchor not in anchors(where):
            problems.append('%s:%d: %s: no heading with that anchor' % (path, number, target))
    return problems


def test_the_link_checker_finds_a_missing_file_and_a_missing_anchor(tmp_path):
    (tmp_path / 'a.md').write_text('# Flying for real\n\n## Set-up, step by step\n\n'
                                   '[ok](b.md) [ok too](#set-up-step-by-step) [anchor](a.md#flying-for-real)\n'
                                   '[gone](missing.md) [no anchor](#nowhere) `[code](not-a-link.md)`\n'
                                   '```\n[fenced](also-not.md)\n```\n[web](https://example.org/x)\n')
    (tmp_path / 'b.md').write_text('# B\n')
    assert broken_links('a.md', str(tmp_path)) == ['a.md:6: missing.md: no such file',
                                    'a.md:6: #nowhere: no heading with that anchor']


@pytest.mark.parametrize('path', markdown_files())
def test_relative_links_and_anchors_lead_somewhere(path):
    assert broken_links(path) == []


def test_the_readme_does_not_send_users_to_the_developers_reference():
    text = open(os.path.join(ROOT, 'README.md'), encoding='utf-8').read()
    assert '../shared' not in text and 'shared/reference' not in text

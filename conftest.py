"""pytest collects the rostest suites too: every ``<package>/test/*.test`` (and ``tests/**/*.test``) file is
one test item that runs ``rostest`` on it (rostest starts its own master on a free port) and reads its
JUnit result. Unit tests (``test_*.py``) are collected as usual.
"""
import os
import subprocess
import xml.etree.ElementTree as ET

import pytest

ROSTEST_TIMEOUT = 900  # safety net only: every .test file carries its own time-limit


def pytest_collect_file(parent, file_path):
    if file_path.suffix == '.test' and 'launch' in file_path.read_text(errors='replace')[:4000]:
        return RostestFile.from_parent(parent, path=file_path)
    return None


class RostestFile(pytest.File):
    def collect(self):
        yield RostestItem.from_parent(self, name=self.path.name)


class RostestFailure(Exception):
    pass


class RostestItem(pytest.Item):
    def runtest(self):
        results = self.config._tmp_path_factory.mktemp('rostest-' + self.path.stem)
        command = ['rostest', '--results-base-dir', str(results), str(self.path)]
        try:
            proc = subprocess.run(command, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                                  timeout=ROSTEST_TIMEOUT, env=dict(os.environ))
        except subprocess.TimeoutExpired as exc:
            raise RostestFailure('rostest did not end within %d s\n%s'
                                 % (ROSTEST_TIMEOUT, (exc.stdout or b'').decode(errors='replace')[-6000:]))
        output = proc.stdout.decode(errors='replace')
        tests, problems = _read_results(results)
        if proc.returncode != 0 or problems or tests == 0:
            raise RostestFailure('rostest exit status %d, %d test cases, problems: %s\n--- output ---\n%s'
                                 % (proc.returncode, tests, problems or 'none', output[-8000:]))

    def repr_failure(self, excinfo):
        if isinstance(excinfo.value, RostestFailure):
            return str(excinfo.value)
        return super().repr_failure(excinfo)

    def reportinfo(self):
        return self.path, 0, 'rostest %s' % self.path.name


def _read_results(directory):
    """(number of test cases, list of failure descriptions) from rostest's JUnit XML files."""
    tests, problems = 0, []
    for root, _, files in os.walk(str(directory)):
        for name in files:
            if not name.endswith('.xml'):
                continue
            try:
                tree = ET.parse(os.path.join(root, name))
            except ET.ParseError as exc:
                problems.append('%s unreadable: %s' % (name, exc))
                continue
            for case in tree.iter('testcase'):
                tests += 1
                for kind in ('failure', 'error'):
                    for node in case.findall(kind):
                        problems.append('%s.%s %s: %s' % (case.get('classname'), case.get('name'), kind,
                                                          (node.get('message') or node.text or '')[:2000]))
    return tests, problems

"""Progress of long map-building steps, reported to a terminal bar, a callback (the node's topic) or nothing.

The engines call ``progress.stage(name, total)`` when a stage starts, ``progress.advance(n)`` as work is
done and ``progress.finish()`` at the end; ``progress.message(text)`` for a line of news.
"""
import sys
import time


class Progress(object):
    """Silent progress: keeps the stage, counts and the time spent in each stage (``times``)."""

    def __init__(self):
        self.name, self.total, self.done = None, 0, 0
        self.times = {}
        self._started = None

    def stage(self, name, total=0):
        self._close_stage()
        self.name, self.total, self.done = name, int(total), 0
        self._started = time.monotonic()
        self.changed()

    def advance(self, n=1):
        self.done += n
        self.changed()

    def message(self, text):
        pass

    def finish(self):
        self._close_stage()
        self.name = None

    def _close_stage(self):
        if self.name is not None and self._started is not None:
            self.times[self.name] = self.times.get(self.name, 0.0) + time.monotonic() - self._started
        self._started = None

    def changed(self):
        """Hook: the stage or its count changed."""

    def fraction(self):
        return float(self.done) / self.total if self.total else 0.0


class CallbackProgress(Progress):
    """Calls ``callback(stage, done, total)`` at every change (the node publishes it)."""

    def __init__(self, callback, log=None):
        Progress.__init__(self)
        self.callback = callback
        self.log = log

    def changed(self):
        self.callback(self.name, self.done, self.total)

    def message(self, text):
        if self.log:
            self.log(text)


class TerminalProgress(Progress):
    """A tqdm bar per stage when tqdm is installed (else one line per stage) on ``stream``."""

    def __init__(self, stream=None, enabled=True):
        Progress.__init__(self)
        self.stream = stream or sys.stderr
        self.enabled = enabled
        self._bar = None
        try:
            import tqdm
            self._tqdm = tqdm.tqdm
        except ImportError:
            self._tqdm = None

    def stage(self, name, total=0):
        self._close_bar()
        Progress.stage(self, name, total)
        if not self.enabled:
            return
        if self._tqdm is not None:
            self._bar = self._tqdm(total=total or None, desc=name, file=self.stream, leave=True,
                                   dynamic_ncols=True)
        else:
            self.stream.write('%s ...\n' % name)

    def advance(self, n=1):
        Progress.advance(self, n)
        if self._bar is not None:
            self._bar.update(n)

    def message(self, text):
        if not self.enabled:
            return
        if self._bar is not None:
            self._bar.write(text, file=self.stream)
        else:
            self.stream.write(text + '\n')

    def finish(self):
        self._close_bar()
        Progress.finish(self)

    def _close_bar(self):
        if self._bar is not None:
            self._bar.close()
            self._bar = None

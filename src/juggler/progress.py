"""Progress of the long commands: a live bar on a terminal, plain lines in a log.

rich draws its live bar only on a terminal. Where stderr goes to a file (a batch job, a
cluster node, ``juggler compare ... 2> log``) it draws nothing until the end, and a
forty-minute comparison would look hung. There, :class:`LoggedProgress` prints one plain
line per task instead: at its first count, then at most every ``log_interval_s``, at least
that often while it runs (a task whose first count takes minutes still says it is under
way), and when it completes::

    practise + evaluate: 12/40 sessions (30 %), 0:05:02 elapsed
"""

from __future__ import annotations

import threading
import time
from typing import Any

from rich.console import Console
from rich.progress import Progress, ProgressColumn, TaskID

LOG_INTERVAL_S = 30.0
"""Seconds between two plain progress lines of one task in a log."""


class LoggedProgress(Progress):
    """rich's :class:`~rich.progress.Progress` on a terminal; plain lines where ``console``
    is not one.

    Parameters
    ----------
    columns
        The live bar's columns (terminal only).
    console
        Where the bar or the lines go.
    title
        What a line is about (``"juggling"``), the task's description its unit (``"runs"``);
        without a title, the task's description is the line's title.
    disable
        Show nothing at all (``--json``, whose output must stay one JSON object).
    transient
        Remove the live bar when done (terminal only).
    log_interval_s
        Seconds between two lines of one task in a log (s); its completion is always logged.
    """

    def __init__(self, *columns: str | ProgressColumn, console: Console,
                 title: str | None = None, disable: bool = False, transient: bool = False,
                 log_interval_s: float = LOG_INTERVAL_S) -> None:
        self.logs = not disable and not console.is_terminal
        # In a log the live display is off; the tasks are still tracked, and logged below.
        super().__init__(*columns, console=console, disable=disable or self.logs,
                         transient=transient)
        self.title = title
        self.log_interval_s = log_interval_s
        self._logged_at: dict[TaskID, float] = {}
        self._logged_state: dict[TaskID, tuple[float, str]] = {}
        self._completed_logged: set[TaskID] = set()
        self._log_lock = threading.Lock()
        self._quiet = threading.Event()
        self._heartbeat: threading.Thread | None = None

    def start(self) -> None:
        super().start()
        if self.logs and self.log_interval_s > 0.0:
            self._quiet.clear()
            self._heartbeat = threading.Thread(target=self._beat, daemon=True)
            self._heartbeat.start()

    def stop(self) -> None:
        if self._heartbeat is not None:
            self._quiet.set()
            self._heartbeat.join()
            self._heartbeat = None
        if self.logs:
            # Work that ended short of its total (a goal not reached, a cap of runs) ends
            # its log with its last count (and description: practice's names its run), not
            # one from up to an interval before.
            for task in list(self.tasks):
                if (task.id in self._logged_at and task.id not in self._completed_logged
                        and self._logged_state.get(task.id)
                        != (task.completed, task.description)):
                    self._log(task.id, force=True)
        super().stop()

    def _beat(self) -> None:
        """In a log, a line for every unfinished task that has been silent for an interval:
        the work between two counts (one practice session, one protocol) can take minutes."""
        while not self._quiet.wait(self.log_interval_s):
            for task in list(self.tasks):
                if not task.finished:
                    self._log(task.id)

    def add_task(self, description: str, *args: Any, **kwargs: Any) -> TaskID:
        task_id = super().add_task(description, *args, **kwargs)
        # Work of unknown size gets its line now, since no count will follow; counted work
        # at its first update, so that an error found before any work is the only line.
        if self.logs and kwargs.get("total", 100.0) is None:
            self._log(task_id)
        return task_id

    def update(self, task_id: TaskID, **kwargs: Any) -> None:
        super().update(task_id, **kwargs)
        if self.logs:
            self._log(task_id)

    def _log(self, task_id: TaskID, *, force: bool = False) -> None:
        with self._log_lock:  # the heartbeat's thread logs too
            task = next(t for t in self.tasks if t.id == task_id)
            done = task.total is not None and task.completed >= task.total
            now = time.monotonic()
            if done:
                if task_id in self._completed_logged:
                    return
                self._completed_logged.add(task_id)
            elif (not force and now - self._logged_at.get(task_id, -float("inf"))
                  < self.log_interval_s):
                return
            self._logged_at[task_id] = now
            self._logged_state[task_id] = (task.completed, task.description)
            title, unit = ((task.description, "") if self.title is None
                           else (self.title, task.description))
            self.console.print(log_line(title, unit, task.completed, task.total,
                                        task.elapsed or 0.0),
                               markup=False, highlight=False, soft_wrap=True)


def log_line(title: str, unit: str, completed: float, total: float | None,
             elapsed_s: float) -> str:
    """One progress line: ``"juggling: 3/10 runs (30 %), 0:01:05 elapsed"``; without a
    total (work of unknown size), ``"benchmarking: short and long runs, 0:01:05 elapsed"``."""
    seconds = int(elapsed_s)
    clock = f"{seconds // 3600}:{seconds // 60 % 60:02d}:{seconds % 60:02d} elapsed"
    unit = f" {unit}" if unit else ""
    if not total:
        return f"{title}: {unit.strip()}, {clock}" if unit else f"{title}: {clock}"
    return f"{title}: {completed:g}/{total:g}{unit} ({100.0 * completed / total:.0f} %), {clock}"

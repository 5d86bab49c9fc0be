"""The training thread: it alone builds and runs the ``StackelbergGame``; everyone else posts to it.

GUI callbacks (viser's thread pool) call ``post`` (a game command: Pause, SetLearningRate, ...), ``start``
or ``reset``; none of them ever touches the game. The game's listener only stores the newest immutable
``Snapshot``, which the drawing loop reads. After a game ends (finished, stopped or failed) the thread keeps
applying posted commands to it, so changing the UAV still recomputes the energies shown, and a ``PlayOn``
makes it train again past its budget; ``reset`` builds a fresh game from new settings. An exception inside
the game stops that game (``StackelbergGame.fail``), is kept in ``latest.error`` for the GUI, and leaves the
thread ready for the next ``reset``.

With ``runs_root`` set, every game built is recorded as a run folder (``core.runs.recorder``); settings with
``resume_from`` rebuild a recorded run from its last checkpoint and record on into its folder.
"""

from __future__ import annotations

import dataclasses
import os
import queue
import sys
import threading
import traceback
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from core.game.events import Command, ReportPreferences, Snapshot, Stop
from core.game.game import StackelbergGame
from core.game.timeline import Timeline
from core.model.params import AgentParams, GameParams, UavParams
from core.model.scenario import Scenario
from core.runs.recorder import RunRecorder
from core.runs.resume import resume_run


@dataclass(frozen=True)
class GameSettings:
    """Everything needed to build a game: what Reset builds from."""

    scenario: Scenario
    algo: str = "gf-dueling"
    seed: int = 0
    uav: UavParams = dataclasses.field(default_factory=UavParams)
    game: GameParams = dataclasses.field(default_factory=GameParams)
    chp: AgentParams | None = None
    """None: Table 1's CHP column for the algorithm."""
    nop: AgentParams | None = None
    """None: Table 1's NOP column for the algorithm."""
    resume_from: Path | None = None
    """A run folder to resume from its last checkpoint (the fields above are then ignored)."""

    def build(self) -> StackelbergGame:
        return StackelbergGame(
            self.scenario, self.algo, self.seed, uav=self.uav, game=self.game, chp=self.chp, nop=self.nop
        )


def lower_thread_priority(increment: int) -> bool:
    """Raise the calling thread's nice value by ``increment``, so that it yields the CPU to the processes and
    threads it competes with (a browser on the same machine, the server's own threads) and runs at full speed
    when nothing competes. Linux only (a thread has its own nice value there); True if it was applied."""
    if increment <= 0 or not sys.platform.startswith("linux"):
        return False
    tid = threading.get_native_id()
    try:
        os.setpriority(os.PRIO_PROCESS, tid, os.getpriority(os.PRIO_PROCESS, tid) + increment)
    except OSError:  # not permitted (e.g. a seccomp sandbox): run at the process's priority
        return False
    return True


class TrainingThread:
    """Owns the current game and the one thread that runs it.

    Args:
        settings: the first game to build.
        autostart: train at once; otherwise the game waits (paused) for ``start``.
        runs_root: record every game built as a run folder under it (None: record nothing).
        on_resume: called from the training thread with the settings of a resumed run's game (what a
            later Reset rebuilds) after it is built.
        nice: the training thread's nice increment (``lower_thread_priority``; 0: the process's priority).
    """

    def __init__(
        self,
        settings: GameSettings,
        autostart: bool = False,
        runs_root: Path | None = None,
        on_resume: Callable[[GameSettings], None] | None = None,
        nice: int = 0,
    ) -> None:
        self.runs_root = runs_root
        self.nice = nice
        self.on_resume = on_resume
        self._requests: queue.Queue[tuple[GameSettings, bool] | None] = queue.Queue()
        self._wake = threading.Event()
        self._lock = threading.Lock()
        self._generation = 0
        self._latest: Snapshot | None = None
        self._latest_game = 0
        """The number (``generation``) of the game ``_latest`` belongs to."""
        self._version = 0
        self.game: StackelbergGame | None = None
        """The current game. Read it for inspection only (tests, benchmarks); post commands instead."""
        self.timeline = Timeline()
        """The current game's replay timeline (``core.game.timeline``): a new one for every game built."""
        self.settings = settings
        self.build_error: str | None = None
        """Set when the last ``reset`` could not build its game (the previous snapshot stays shown)."""
        self._ready = threading.Event()
        self.preferences_wanted = False
        """Whether the games' snapshots carry the CHP's Q-values (``report_preferences``): this game's and
        every game built after it."""
        self._requests.put((settings, autostart))
        self._thread = threading.Thread(target=self._main, name="training", daemon=True)
        self._thread.start()

    # ------------------------------------------------------------------ any thread

    @property
    def latest(self) -> Snapshot | None:
        """The newest snapshot of the current game (None before the first game is built)."""
        return self._latest

    @property
    def generation(self) -> int:
        """Grows by one with every game built (Reset, a new scenario, Start after the end, a resumed run)."""
        return self._generation

    def newest(self) -> tuple[int, Snapshot | None]:
        """(the number of its game, the newest snapshot), read together. ``generation`` already counts a game
        still being built, while ``latest`` is the previous game's until the new one publishes; a chart
        numbered by ``generation`` would draw the old game's curve as the new game's."""
        with self._lock:
            return self._latest_game, self._latest

    @property
    def version(self) -> int:
        """Grows by one with every stored snapshot: a cheap "anything new?" test for the drawing loop."""
        return self._version

    def wait_ready(self, timeout: float | None = None) -> bool:
        """Block until the first game is built (or failed to build)."""
        return self._ready.wait(timeout)

    def post(self, command: Command) -> None:
        """Queue a command for the current game (applied before its next epoch, at once if it has ended)."""
        game = self.game
        if game is not None:
            game.post(command)
        self._wake.set()

    def report_preferences(self, on: bool) -> None:
        """Have the snapshots carry the CHP's Q-values (``Snapshot.chp_preferences``) or not, from this
        game on; reading them changes nothing in the game."""
        self.preferences_wanted = bool(on)
        self.post(ReportPreferences(self.preferences_wanted))

    def start(self) -> None:
        """Begin or resume training; a game that has ended is rebuilt from its settings and started."""
        game, snap = self.game, self._latest
        if game is None or (snap is not None and snap.done):
            self.reset(self.settings, autostart=True)
        else:
            from core.game.events import Resume

            self.post(Resume())

    def reset(self, settings: GameSettings, autostart: bool = False) -> None:
        """Stop the current game and build a new one from ``settings`` (in the training thread)."""
        self._requests.put((settings, autostart))
        game = self.game
        if game is not None:
            game.post(Stop())
        self._wake.set()

    def close(self, timeout: float = 5.0) -> None:
        """Stop training and end the thread."""
        self._requests.put(None)
        game = self.game
        if game is not None:
            game.post(Stop())
        self._wake.set()
        self._thread.join(timeout)

    @property
    def alive(self) -> bool:
        return self._thread.is_alive()

    # ------------------------------------------------------------------ the training thread

    def _store(self, generation: int, snapshot: Snapshot) -> None:
        if generation == self._generation:  # a stopped game's late snapshots are ignored
            with self._lock:
                self._latest, self._latest_game = snapshot, generation
            self._version += 1

    def _next_request(self) -> tuple[GameSettings, bool] | None:
        request = self._requests.get()
        while True:  # only the newest pending request matters
            try:
                later = self._requests.get_nowait()
            except queue.Empty:
                return request
            request = None if later is None or request is None else later

    def _main(self) -> None:
        lower_thread_priority(self.nice)
        while True:
            request = self._next_request()
            if request is None:
                return
            self._play(*request)

    def _play(self, settings: GameSettings, autostart: bool) -> None:
        self._generation += 1
        generation = self._generation
        resumed = settings.resume_from is not None
        try:
            if resumed:
                game, _ = resume_run(settings.resume_from)  # the recorder is subscribed to the game
                settings = GameSettings(
                    scenario=game.scenario,
                    algo=game.algo,
                    seed=game.seed,
                    uav=game.uav,
                    game=game.params,
                    chp=game.chp_params,
                    nop=game.nop_params,
                )
            else:
                game = settings.build()
                if self.runs_root is not None:
                    RunRecorder.create(self.runs_root, game, instance=settings.scenario.name)
        except Exception as e:  # bad settings should have been refused by the GUI; report, keep serving
            self.build_error = f"{type(e).__name__}: {e}"
            self._version += 1
            self._ready.set()
            return
        self.build_error = None
        self.settings = settings
        if resumed and self.on_resume is not None:
            self.on_resume(settings)
        timeline = Timeline()
        game.subscribe(timeline.observe)
        game.subscribe(lambda snap: self._store(generation, snap))
        if not autostart:
            game.paused = True  # before the first epoch: the game waits for Resume
        game.report_preferences = self.preferences_wanted
        first = game.snapshot()
        timeline.observe(first)
        self.timeline = timeline
        self.game = game
        if game.report_preferences != self.preferences_wanted:  # asked for while it was being built
            game.post(ReportPreferences(self.preferences_wanted))
        self._store(generation, first)
        self._ready.set()
        while True:
            try:
                game.run()
            except Exception as e:
                self._fail(game, generation, e)
            if not self._while_ended(game, generation):
                return
            # PlayOn revived the game: the rest of it goes into a run folder of its own (the finished run's
            # folder stays as it ended), which holds the whole game from its first epoch.
            if self.runs_root is not None:
                try:
                    RunRecorder.create(self.runs_root, game, instance=settings.scenario.name)
                except Exception as e:  # the game trains on unrecorded
                    print(f"dashboard: recording the game played on failed: {e}", file=sys.stderr)

    def _while_ended(self, game: StackelbergGame, generation: int) -> bool:
        """The game has ended: keep applying the commands posted to it (UAV, height, ...) until the next
        request (False) or until one of them makes it train again (``PlayOn``: True)."""
        while self._requests.empty():
            self._wake.wait(0.25)
            self._wake.clear()
            if not self._requests.empty():
                break
            try:
                game.step()  # a game that is done only applies its queued commands here
            except Exception as e:
                self._fail(game, generation, e)
            if not game.done:
                return True
        return False

    def _fail(self, game: StackelbergGame, generation: int, error: Exception) -> None:
        where = traceback.extract_tb(error.__traceback__)[-1] if error.__traceback__ else None
        message = f"{type(error).__name__}: {error}"
        if where is not None:
            message += f" (at {where.filename.rsplit('/', 1)[-1]}:{where.lineno})"
        try:
            game.fail(message)
        except Exception:
            snap = self._latest
            if snap is not None:
                self._store(generation, dataclasses.replace(snap, error=message, done=True))

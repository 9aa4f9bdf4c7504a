"""Extraction trials in the console: attempts recorded against the locked AT (from the panel's
buttons or the API) and Table I of the paper, success rate per quality level, shown live."""

from __future__ import annotations

from operator_ui import ConsoleScene
from server.console.text import trial_rates_table
from server.demos.service import DemoService
from server.errors import ConsoleError
from server.storage import ExtractionTrial, Store


class NoTargetError(ConsoleError, LookupError):
    """A trial without an AT: none given and none locked."""


class ConsoleTrials:
    """Records trials in `store`, tells the demonstration recorder their outcome and redraws
    the trials panel of `scene`."""

    def __init__(self, store: Store, scene: ConsoleScene, demos: DemoService) -> None:
        self.store, self.scene, self.demos = store, scene, demos

    def record(self, success: bool, note: str = "", at_id: int | None = None) -> ExtractionTrial:
        """Record an extraction attempt against `at_id` (default: the locked AT); NoTargetError
        when neither is given."""
        at_id = at_id if at_id is not None else self.store.get_lock().at_id
        if at_id is None:
            raise NoTargetError(
                "no AT is locked: lock a target (or give at_id) before recording a trial"
            )
        trial = self.store.add_extraction_trial(at_id, success, note)
        self.demos.outcome(trial)
        self.show_rates()
        return trial

    def record_from_console(self, success: bool, note: str) -> None:
        """The panel's Record success / Record failure: the outcome or the refusal as a notice."""
        try:
            trial = self.record(success, note)
        except LookupError as e:
            self.scene.notify(str(e))
            return
        self.scene.notify(f"trial {trial.id} recorded: {'success' if success else 'failure'}")

    def show_rates(self) -> None:
        """Table I of the paper in the console: success rate per quality level and per AT."""
        rates = self.store.success_rates()
        levels = [(q, r.count, r.successes) for q, r in rates.per_quality.items()]
        self.scene.set_trial_rates(trial_rates_table(rates), levels)

"""The target lock and the extraction trials in the Store (the paper's Table I)."""

from __future__ import annotations

from sqlalchemy import select
from sqlalchemy.orm import Session

from server.storage import convert, trials
from server.storage.base import StoreBase, idempotent_read
from server.storage.models import (
    LOCK_ROW_ID,
    ATRow,
    ATSetRow,
    ExtractionTrialRow,
    TargetLockRow,
    utc_now,
)
from server.storage.records import ExtractionTrial, SuccessRates, TargetLock


class LockAndTrialQueries(StoreBase):
    """The target_lock row and the extraction_trials table."""

    # --- target lock -------------------------------------------------------------------------
    @idempotent_read
    def get_lock(self) -> TargetLock:
        with self._transaction() as session:
            return self._lock(session)

    def set_lock(self, at_id: int | None, by: str) -> TargetLock:
        """Lock the AT `at_id` as the target (None releases the lock); `by` names who did it."""
        with self._transaction() as session:
            if at_id is not None:
                self._get(session, ATRow, at_id)
            row = session.get(TargetLockRow, LOCK_ROW_ID)
            if row is None:
                row = TargetLockRow(id=LOCK_ROW_ID)
                session.add(row)
            row.at_id = at_id
            row.locked_at = None if at_id is None else utc_now()
            row.locked_by = by
            session.flush()
            return self._lock(session)

    def _lock(self, session: Session) -> TargetLock:
        row = session.get(TargetLockRow, LOCK_ROW_ID)
        if row is None or row.at_id is None:
            return TargetLock(None, None, None, None, None)
        at_row = self._get(session, ATRow, row.at_id)
        set_row = self._get(session, ATSetRow, at_row.at_set_id)
        return TargetLock(
            at_id=row.at_id,
            at_key=at_row.at_key,
            component_id=set_row.component_id,
            locked_at=convert.aware(row.locked_at),
            locked_by=row.locked_by,
        )

    # --- extraction trials -------------------------------------------------------------------
    def add_extraction_trial(self, at_id: int, success: bool, note: str = "") -> ExtractionTrial:
        with self._transaction() as session:
            self._get(session, ATRow, at_id)
            row = ExtractionTrialRow(at_id=at_id, success=bool(success), note=note)
            session.add(row)
            session.flush()
            return convert.trial_record(row)

    @idempotent_read
    def list_extraction_trials(self, at_id: int | None = None) -> list[ExtractionTrial]:
        """Every trial (of one AT), oldest first; the history a page at a time: `trial_page`."""
        query = select(ExtractionTrialRow).order_by(ExtractionTrialRow.id)
        if at_id is not None:
            query = query.where(ExtractionTrialRow.at_id == at_id)
        with self._transaction() as session:
            return [convert.trial_record(r) for r in session.scalars(query)]

    @idempotent_read
    def trial_page(
        self,
        limit: int,
        before: int | None = None,
        *,
        at_id: int | None = None,
        component_id: int | None = None,
    ) -> list[trials.TrialLine]:
        """At most `limit` trials with their AT, newest first, with ids below `before` (the
        last id of the previous page), optionally of one AT or one component."""
        query = trials.trial_lines_query(
            component_id, at_id, newest_first=True, limit=limit, before=before
        )
        with self._transaction() as session:
            return [trials.trial_line(*row) for row in session.execute(query)]

    @idempotent_read
    def success_rates(self, component_id: int | None = None) -> SuccessRates:
        """Extraction success per AT and per quality level (the paper's Table I), of all
        components or of one; counted by the database."""
        with self._transaction() as session:
            rows = [tuple(r) for r in session.execute(trials.rates_query(component_id))]
        return trials.success_rates(rows)

    @idempotent_read
    def export_trials_csv(self, component_id: int | None = None) -> str:
        """Every extraction trial with its AT as CSV (header `trials.CSV_COLUMNS`), read from
        the database in batches."""
        query = trials.trial_lines_query(component_id).execution_options(yield_per=2000)
        with self._transaction() as session:
            return trials.trials_csv(trials.trial_line(*row) for row in session.execute(query))

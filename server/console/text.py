"""The console's panel texts made from stored records: the locked AT's details and the trials'
success rates (the paper's Table I)."""

from __future__ import annotations

from server.storage import SuccessRates
from sim.affordance_template import AffordanceTemplate


def lock_details(at: AffordanceTemplate) -> str:
    """Markdown of a locked AT: quality, d_h, caging, robustness and its simulated holds."""
    pulses = ", ".join(str(p) for p in at.actuation)
    v = at.validation
    held = ", ".join(d for d, ok in v.holds.items() if ok) or "none"
    loose = ", ".join(at.fingers_without_contact) or "none"
    return (
        f"**Locked target: {at.id}**\n\n"
        f"- quality: **{at.quality}**\n- d_h: {at.d_h * 1000:.1f} mm "
        f"(normalised {at.d_h_normalized:.2f})\n- caging: {'yes' if at.caging else 'no'}"
        f"\n- robustness: **{at.robustness:.2f}** (simulated: holds against gravity "
        f"along {held}; extraction {'OK' if v.extracted else 'FAILED'}, part moved "
        f"{1000 * v.extraction_translation_m:.0f} mm in the hand)"
        f"{_margin_line(at)}"
        f"\n- fingers touching nothing: {loose}"
        f"\n- commanded pulses (with preload): [{pulses}]"
    )


def _margin_line(at: AffordanceTemplate) -> str:
    """The extraction margin in newtons and the perturbed runs' pass rate, where measured."""
    v = at.validation
    parts = []
    if v.extraction_margin_n is not None:
        parts.append(
            f"\n- extraction margin: **{v.extraction_margin_n:.1f} N** beyond the part's "
            "retention (simulated)"
        )
    if v.robustness_pass_rate is not None:
        parts.append(
            f"\n- perturbed runs extracting: {100 * v.robustness_pass_rate:.0f} % of "
            f"{v.robustness_runs}"
        )
    return "".join(parts)


def trial_rates_table(rates: SuccessRates) -> str:
    """Markdown tables: success rate per quality level, then per AT."""
    lines = ["| level | trials | successes | rate |", "|---|---|---|---|"]
    for level, r in rates.per_quality.items():
        rate = "-" if r.rate is None else f"{100 * r.rate:.0f} %"
        lines.append(f"| {level} | {r.count} | {r.successes} | {rate} |")
    if rates.per_at:
        lines += ["", "| AT | level | trials | rate |", "|---|---|---|---|"]
        for a in rates.per_at:
            rate = "-" if a.result.rate is None else f"{100 * a.result.rate:.0f} %"
            lines.append(f"| {a.at_key} | {a.quality} | {a.result.count} | {rate} |")
    return "\n".join(lines)

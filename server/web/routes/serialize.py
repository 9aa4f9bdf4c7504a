"""JSON shapes of the API (records -> plain dicts)."""

from __future__ import annotations

from typing import Any

from server.console.targets import LockView
from server.storage import ATRecord, ComponentRecord, JobRecord
from sim.at_file import validation_to_dict


def component_json(c: ComponentRecord) -> dict[str, Any]:
    return {
        "id": c.id,
        "name": c.name,
        "description": c.description,
        "appliance_id": c.appliance_id,
        "mass": c.mass,
        "com_object": c.com_object.tolist(),
        "appliance_T_object": c.appliance_T_object.tolist(),
        "extraction_direction": c.extraction_direction.tolist(),
        "source": c.source,
        "mesh_sha256": c.mesh_sha256,
        "created_at": c.created_at.isoformat(),
    }


def at_json(at: ATRecord) -> dict[str, Any]:
    t = at.template
    return {
        "id": at.id,
        "key": t.id,
        "component_id": at.component_id,
        "rank": at.rank,
        "object_T_palm": t.object_T_palm.tolist(),
        "actuation": list(t.actuation),
        "joint_positions": t.joint_positions,
        "caging": t.caging,
        "d_h": t.d_h,
        "d_h_normalized": t.d_h_normalized,
        "color": list(t.color),
        "quality": t.quality,
        "points": t.points.tolist(),
        "contact_links": list(t.contact_links),
        "contact_actuation": list(t.contact_actuation),
        "target_joint_positions": t.target_joint_positions,
        "fingers_without_contact": list(t.fingers_without_contact),
        "approach": {
            "object_T_pregrasp": t.approach.object_T_pregrasp.tolist(),
            "preshape_actuation": list(t.approach.preshape_actuation),
            "standoff_m": t.approach.standoff_m,
        },
        "validation": validation_to_dict(t.validation),
        "robustness": t.robustness,
    }


def job_json(job: JobRecord, ats_count: int | None = None) -> dict[str, Any]:
    return {
        "id": job.id,
        "component_id": job.component_id,
        "status": job.status,
        "trials_done": job.trials_done,
        "trials_total": job.trials_total,
        "caging_so_far": job.caging_so_far,
        "message": job.message,
        "ats_count": ats_count,
        "created_at": job.created_at.isoformat(),
        "started_at": job.started_at.isoformat() if job.started_at else None,
        "finished_at": job.finished_at.isoformat() if job.finished_at else None,
        "first_at_visible_at": job.first_at_visible_at.isoformat()
        if job.first_at_visible_at
        else None,
    }


def lock_json(view: LockView) -> dict[str, Any]:
    lock = view.lock
    return {
        "at_id": lock.at_id,
        "at_key": lock.at_key,
        "component_id": lock.component_id,
        "locked_at": lock.locked_at.isoformat() if lock.locked_at else None,
        "locked_by": lock.locked_by,
        "at": at_json(view.at) if view.at is not None else None,
    }


__all__ = ["at_json", "component_json", "job_json", "lock_json"]

"""One JSON file per finished job, written atomically as the job completes: a killed sweep loses nothing.

``<out>/jobs/<job key>.json`` holds ``{"format", "version", "key", "code", "spec", "result"}``. A file whose
key or spec does
not match the job (or that cannot be read) counts as missing, so the job runs again and replaces it.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from core.atomic import write_text_atomic
from core.experiments.protocol import JOB_FORMAT_VERSION, JobSpec, code_fingerprint

RESULT_FORMAT = "uav-wsn-experiment-job"


class ResultStore:
    """The finished jobs of one output folder."""

    def __init__(self, out: str | Path) -> None:
        self.folder = Path(out) / "jobs"

    def path(self, spec: JobSpec) -> Path:
        return self.folder / f"{spec.key}.json"

    def save(self, spec: JobSpec, result: dict[str, Any]) -> None:
        doc = {
            "format": RESULT_FORMAT,
            "version": JOB_FORMAT_VERSION,
            "key": spec.key,
            "code": code_fingerprint(),
            "spec": spec.to_dict(),
            "result": result,
        }
        write_text_atomic(self.path(spec), json.dumps(doc, separators=(",", ":"), allow_nan=True))

    def load(self, spec: JobSpec) -> dict[str, Any] | None:
        """The stored result of ``spec``, or None when it has not finished (or its file is unusable)."""
        try:
            doc = json.loads(self.path(spec).read_text())
        except (OSError, ValueError):
            return None
        if (
            not isinstance(doc, dict)
            or doc.get("format") != RESULT_FORMAT
            or doc.get("key") != spec.key
            or doc.get("spec") != spec.to_dict()
            or not isinstance(doc.get("result"), dict)
        ):
            return None
        return doc["result"]

    def split(self, specs: list[JobSpec]) -> tuple[dict[str, dict[str, Any]], list[JobSpec]]:
        """(results of the finished jobs by key, the jobs still to run)."""
        done: dict[str, dict[str, Any]] = {}
        todo: list[JobSpec] = []
        for spec in specs:
            if spec.key in done:
                continue
            result = self.load(spec)
            if result is None:
                if spec not in todo:
                    todo.append(spec)
            else:
                done[spec.key] = result
        return done, todo

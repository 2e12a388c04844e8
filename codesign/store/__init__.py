"""Where trials live: the storage (URL, heartbeat, artifact store) and what a trial records."""

from codesign.store.record import TrialRecord
from codesign.store.storage import RUNS_DIR, artifact_store, default_url, open_storage, read_storage

__all__ = ["RUNS_DIR", "TrialRecord", "artifact_store", "default_url", "open_storage", "read_storage"]

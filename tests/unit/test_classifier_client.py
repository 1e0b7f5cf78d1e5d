"""The Zenoh classify client turns every error reply into a ClassifierError (never a crash)."""

from __future__ import annotations

import json

import pytest

from pushlab.classifier.client import ClassifierError, _error_of


def test_the_services_json_error_keeps_its_status_and_reason():
    err = _error_of(json.dumps({"status": 422, "detail": "features: expected 3 columns"}).encode(), "push")
    assert (err.status, err.detail) == (422, "features: expected 3 columns")


@pytest.mark.parametrize(("raw", "status"), [(b"Timeout", 504), (b"", 502), (b"\xff\xfe not json", 502), (b"[1]", 502)])
def test_zenohs_own_or_a_malformed_error_is_a_classifier_error(raw, status):
    err = _error_of(raw, "push")
    assert isinstance(err, ClassifierError) and err.status == status
    assert "pushlab/classifier/push" in err.detail

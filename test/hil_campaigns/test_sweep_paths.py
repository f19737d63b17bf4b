"""Dotted paths into a campaign document: keys, indices, selectors, and errors naming what is there."""

from __future__ import annotations

import pytest
import yaml

from hil_campaigns.errors import CampaignError
from hil_campaigns.sweep import get_path, set_path


def test_dotted_paths_get_and_set_keys_indices_and_selectors(kit) -> None:
    doc = yaml.safe_load(kit.base_text)
    set_path(doc, "faults.0.magnitude", 2.0)
    set_path(doc, "faults[fault_id=f1].onset_s", 3.0)
    set_path(doc, "faults[0].duration_s", 4.0)
    set_path(doc, "wind.gust_tau_s", 1.5)  # a new key in an existing mapping is allowed
    assert get_path(doc, "faults.0.magnitude") == 2.0
    assert doc["faults"][0]["onset_s"] == 3.0 and doc["faults"][0]["duration_s"] == 4.0
    assert doc["wind"] == {"vel_ned_mps": [0.0, 0.0, 0.0], "gust_std_mps": 0.0, "gust_tau_s": 1.5}


def test_a_path_that_does_not_exist_names_what_is_there(kit) -> None:
    doc = yaml.safe_load(kit.base_text)
    with pytest.raises(CampaignError, match=r"index 3 out of range for a list of 1 items \(0..0\)"):
        set_path(doc, "faults.3.magnitude", 1.0)
    with pytest.raises(CampaignError, match="no key 'windd' in a mapping with keys: name, seed"):
        set_path(doc, "windd.gust_std_mps", 1.0)
    with pytest.raises(CampaignError, match=r"\[fault_id=f9\] matches 0 items; allowed values of fault_id: f1"):
        get_path(doc, "faults[fault_id=f9].onset_s")
    with pytest.raises(CampaignError, match="ends with '.'"):
        get_path(doc, "faults.")

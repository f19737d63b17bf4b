"""Every shipped campaign is runnable as shipped, not only loadable: its constellation-fidelity GNSS
receivers accept the campaign's start epoch (the shipped almanac covers February 2018 only)."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import pytest

from hil_campaigns.campaign import load_campaign
from hil_sensors.models.config import load_chip
from hil_sensors.models.gnss_receivers import make_gnss_receiver

ROOT = Path(__file__).resolve().parents[2]
CAMPAIGNS = sorted((ROOT / "config" / "campaigns").rglob("*.yaml"))


def _constellation_sensors(campaign):
    for name, spec in campaign.sensors.items():
        if spec.kind == "gnss":
            cfg = load_chip(spec.chip)
            if spec.fidelity:
                cfg = dataclasses.replace(cfg, fidelity=spec.fidelity)
            if cfg.fidelity == "constellation":
                yield name, cfg


@pytest.mark.parametrize("path", CAMPAIGNS, ids=lambda p: str(p.relative_to(ROOT / "config" / "campaigns")))
def test_constellation_receivers_accept_the_campaign_start_epoch(path):
    campaign = load_campaign(path)
    for name, cfg in _constellation_sensors(campaign):
        make_gnss_receiver(cfg, name, campaign.faults, start_epoch_utc=campaign.start_epoch)


def test_the_library_has_constellation_campaigns_to_check():
    assert sum(1 for p in CAMPAIGNS if any(True for _ in _constellation_sensors(load_campaign(p)))) >= 4

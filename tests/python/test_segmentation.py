"""Vein segmentation: the UNet and its checkpoints, detection, training, the shipped model, and
the newest-frame service logic (LCM's in-process memq:// provider: no network)."""

from __future__ import annotations

import json
from dataclasses import asdict

import lcm
import numpy as np
import pytest
import torch
from robdvt_lcm import us_frame_t, vessel_obs_t

from robdvt import _core
from robdvt.cli import main
from robdvt.runtime.controller_process import DEFAULT_PHANTOM
from robdvt.segmentation.commands import SHIPPED_MODEL
from robdvt.segmentation.data import load_frame_set
from robdvt.segmentation.model import (
    Checkpoint,
    Detection,
    UNet,
    UNetConfig,
    load_checkpoint,
    save_checkpoint,
)
from robdvt.segmentation.segmenter import Segmenter, pixel_to_base
from robdvt.segmentation.serve import VesselService
from robdvt.segmentation.train import TrainSettings, train
from robdvt.sim.dataset import write_dataset

GEOMETRY = {"width": 256, "height": 256, "footprint": 0.0375, "depth": 0.055}


def test_unet_keeps_the_frame_size_and_checkpoints_round_trip(tmp_path):
    torch.manual_seed(0)
    model = UNet(UNetConfig(base_channels=4, levels=3, input_size=64, input_rows=128)).eval()
    frames = torch.rand(2, 1, 256, 256)
    with torch.inference_mode():
        logits = model.frame_logits(frames)
    assert logits.shape == frames.shape
    path = tmp_path / "unet.pt"
    save_checkpoint(path, Checkpoint(model, GEOMETRY, Detection(min_area_px=7), {"note": "x"}))
    loaded = load_checkpoint(path)
    assert loaded.detection.min_area_px == 7 and loaded.metadata == {"note": "x"}
    with torch.inference_mode():
        assert torch.equal(loaded.model.frame_logits(frames), logits)


def test_bad_checkpoints_are_named_in_the_error(tmp_path):
    with pytest.raises(FileNotFoundError, match="nothing.pt"):
        load_checkpoint(tmp_path / "nothing.pt")
    foreign = tmp_path / "foreign.pt"
    torch.save({"format": "something-else"}, foreign)
    with pytest.raises(ValueError, match="foreign.pt.*format"):
        load_checkpoint(foreign)
    with pytest.raises(ValueError, match="input_size"):
        UNetConfig(levels=4, input_size=100)


def _segmenter_with(detection: Detection) -> Segmenter:
    model = UNet(UNetConfig(base_channels=2, levels=1, input_size=16))
    return Segmenter(Checkpoint(model, GEOMETRY, detection))


def test_detection_keeps_the_component_with_most_probability_mass_and_rejects_specks():
    segmenter = _segmenter_with(Detection(threshold=0.5, min_area_px=12, min_confidence=0.6))
    probability = np.zeros((256, 256), dtype=np.float32)
    probability[40:50, 100:120] = 0.95   # 200 px: the vein
    probability[80:95, 30:45] = 0.55     # 225 px, but a weak blob
    probability[10:12, 10:12] = 1.0      # 4 px speck
    found, mask, confidence = segmenter.detect(probability)
    assert found and mask.sum() == 200 and confidence == pytest.approx(0.95)
    speck = np.zeros_like(probability)
    speck[10:13, 10:13] = 0.99           # 9 px < min_area_px
    assert segmenter.detect(speck)[0] is False
    faint = np.zeros_like(probability)
    faint[40:50, 100:120] = 0.55         # mean probability below min_confidence
    found, mask, confidence = segmenter.detect(faint)
    assert not found and not mask.any() and confidence == pytest.approx(0.55)


def test_pixel_to_base_is_the_simulators_image_to_base_transform():
    simulator = _core.UltrasoundSimulator(_core.Phantom.from_file(str(DEFAULT_PHANTOM)))
    position, quaternion = simulator.place_on_oracle_path(0.4, 3.0, 0.002)
    rows, cols = np.array([0.0, 37.5, 200.25]), np.array([0.0, 128.0, 255.0])
    expected = simulator.pixel_to_base(position, quaternion, rows, cols)
    for row, col, point in zip(rows, cols, expected):
        assert np.allclose(pixel_to_base(row, col, simulator.geometry, position, quaternion), point,
                           atol=1e-12)


def test_training_on_tiny_data_lowers_the_loss_and_writes_a_reproducible_record(tmp_path):
    settings = TrainSettings(train_n=48, val_n=16, data_seed=11, val_seed=12, epochs=6,
                             batch_size=8, base_channels=4, levels=2, input_size=64, threads=2)
    out = tmp_path / "tiny.pt"
    metadata = train(settings, out, cache=tmp_path / "cache", progress=False)
    losses = [epoch["train_loss"] for epoch in metadata["history"]]
    assert len(losses) == 6
    assert losses[-1] < 0.8 * losses[0], losses
    record = json.loads(out.with_suffix(".json").read_text())
    assert record["command"].startswith(f"robdvt seg train --out {out} --train-n 48")
    assert record["training_frames"] == 48 and record["settings"]["data_seed"] == 11
    assert record["phantom_seeds_shared_by_training_and_validation"] == 0
    assert set(record["training_phantom_seeds"]) == load_frame_set(
        tmp_path / "cache" / "train-seed11-n48", progress=False).phantom_seeds
    assert load_checkpoint(out).metadata["training_phantom_seeds"] == record["training_phantom_seeds"]


def test_shipped_model_is_small_documented_and_segments_fresh_random_frames(tmp_path):
    assert SHIPPED_MODEL.stat().st_size <= 10e6
    record = json.loads(SHIPPED_MODEL.with_suffix(".json").read_text())
    assert record["command"].startswith("robdvt seg train --out models/segmentation/unet.pt")
    assert record["settings"] == asdict(TrainSettings())  # `robdvt seg train` defaults rebuild it
    # A fresh `robdvt sim us-dataset --randomize` set: seeds training never used.
    write_dataset(DEFAULT_PHANTOM, 48, tmp_path, randomized=True, seed=90210, progress=False)
    frames = load_frame_set(tmp_path, progress=False)
    assert not frames.phantom_seeds & set(record["training_phantom_seeds"])
    segmenter = Segmenter(SHIPPED_MODEL)
    dice, found_absent = [], []
    for image, mask in zip(frames.images, frames.masks > 0):
        result = segmenter.segment(image)
        if mask.any():
            dice.append(2.0 * (result.mask & mask).sum() / (result.mask.sum() + mask.sum()))
        else:
            found_absent.append(result.found)
    assert len(dice) >= 24, len(dice)
    assert np.mean(dice) >= 0.85, dice
    assert sum(found_absent) <= 1, found_absent


def test_seg_eval_reports_every_metric_the_issue_names(tmp_path):
    out = tmp_path / "eval.json"
    assert main(["seg", "eval", "--phantom", str(DEFAULT_PHANTOM), "--n", "10", "--json", str(out),
                 "--seed", "3"]) == 0
    report = json.loads(out.read_text())
    for key in ("dice", "iou", "centroid_err_mm", "detection_rate", "false_positive_rate",
                "infer_ms_p50", "infer_ms_p99", "artery_as_vein"):
        assert report[key] is not None, key
    assert report["frames"] == 10 and report["present"] + report["absent"] == 10


def _frame(index: int, image: np.ndarray, position, quaternion, in_contact: bool = True) -> bytes:
    message = us_frame_t()
    message.utime = 1000 * index
    message.index = index
    message.width, message.height = image.shape[1], image.shape[0]
    message.footprint, message.depth = GEOMETRY["footprint"], GEOMETRY["depth"]
    message.position = list(position)
    message.orientation = list(quaternion)
    message.force = 3.0
    message.in_contact = in_contact
    message.image_size = image.size
    message.image = image.tobytes()
    return message.encode()


def test_service_segments_only_the_newest_frame_and_counts_what_it_dropped():
    simulator = _core.UltrasoundSimulator(_core.Phantom.from_file(str(DEFAULT_PHANTOM)))
    position, quaternion = simulator.place_on_oracle_path(0.3, 1.0)
    frame = simulator.simulate(position, quaternion)
    assert frame["mask_pixels"] > 0
    lc = lcm.LCM("memq://")
    observations: list[vessel_obs_t] = []
    lc.subscribe("VESSEL_OBS", lambda channel, data: observations.append(vessel_obs_t.decode(data)))
    service = VesselService(Segmenter(SHIPPED_MODEL), lc)
    black = np.zeros((256, 256), dtype=np.uint8)
    for index in (0, 1, 2, 4):  # index 3 never sent: a frame lost in transport
        lc.publish("US_FRAME", _frame(index, black, position, quaternion, in_contact=False))
    lc.publish("US_FRAME", _frame(5, frame["image"], position, quaternion))
    service.drain(0.1)
    message = service.process_pending()
    assert service.process_pending() is None  # nothing queued behind the newest frame
    assert message is not None and message.frame_index == 5 and message.utime == 5000
    assert service.stats.received == 5 and service.stats.dropped == 4 and service.stats.missed == 1
    assert message.dropped == 4
    assert message.found
    truth = np.asarray(frame["mask_centroid_b"])
    assert np.linalg.norm(np.asarray(message.centroid_b) - truth) < 0.5e-3
    assert np.allclose(message.centroid_b, pixel_to_base(*message.centroid_px, GEOMETRY, position,
                                                         quaternion))
    assert abs(message.lumen_area_mm2 - frame["mask_area"] * 1e6) < 0.2 * frame["mask_area"] * 1e6
    assert list(message.orientation) == list(quaternion)
    # A black (no contact) frame is answered without the network, and a frame of another
    # geometry is rejected, not segmented.
    lc.publish("US_FRAME", _frame(6, black, position, quaternion, in_contact=False))
    service.drain(0.1)
    assert service.process_pending().found is False
    lc.publish("US_FRAME", _frame(7, np.zeros((128, 256), dtype=np.uint8), position, quaternion))
    service.drain(0.1)
    assert service.process_pending() is None and service.stats.rejected == 1
    service.drain(0.1)
    assert [obs.frame_index for obs in observations] == [5, 6]

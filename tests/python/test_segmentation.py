"""Vein segmentation: the UNet and its checkpoints, detection and lumen states, calibration,
training, the shipped model, and the newest-frame service logic (LCM's in-process memq://
provider: no network)."""

from __future__ import annotations

import json
import shlex
from dataclasses import asdict

import lcm
import numpy as np
import pytest
import torch
from robdvt._core import channels
from robdvt_lcm import us_frame_t, vessel_obs_t

from robdvt import _core
from robdvt.cli import build_parser, main
from robdvt.runtime.controller_process import DEFAULT_PHANTOM
from robdvt.segmentation.commands import PREDECESSOR, SHIPPED_MODEL
from robdvt.segmentation.data import (
    load_frame_set,
    lumen_state,
    ramp_forces,
    state_index,
    write_placement_dataset,
)
from robdvt.segmentation.evaluate import FrameScore, state_summary
from robdvt.segmentation.model import (
    LUMEN_STATES,
    OUTSIDE_ROI_LOGIT,
    Checkpoint,
    Detection,
    OnnxRuntimeModel,
    UNet,
    UNetConfig,
    depth_to_space,
    load_checkpoint,
    save_checkpoint,
    space_to_depth,
)
from robdvt.segmentation.segmenter import (
    Segmenter,
    TorchModel,
    accept,
    segmentation_of,
    vein_candidate,
)
from robdvt.segmentation.serve import VesselService
from robdvt.segmentation.train import (
    TrainSettings,
    check_roi,
    fit_temperature,
    loss_function,
    train,
)
from robdvt.sim.dataset import write_dataset

GEOMETRY = {"width": 256, "height": 256, "footprint": 0.0375, "depth": 0.055}
V2_SMALL = UNetConfig(base_channels=4, levels=2, input_size=256, input_rows=64, roi_rows=64,
                      channels=(4, 8, 8), unshuffle_rows=2, unshuffle_cols=4, state_head=True)


def test_unet_keeps_the_frame_size_and_checkpoints_round_trip(tmp_path):
    torch.manual_seed(0)
    for config in (UNetConfig(base_channels=4, levels=3, input_size=64, input_rows=128), V2_SMALL):
        model = UNet(config).eval()
        frames = torch.rand(2, 1, 256, 256)
        with torch.inference_mode():
            logits = model.frame_logits(frames)
            _, state = model.roi_outputs(model.roi_of(frames))
        assert logits.shape == frames.shape
        if config.roi_rows:  # rows below the ROI are "certainly not vein"
            assert torch.all(logits[..., config.roi_rows:, :] == OUTSIDE_ROI_LOGIT)
            assert state.shape == (2, len(LUMEN_STATES))
        path = tmp_path / "unet.pt"
        save_checkpoint(path, Checkpoint(model, GEOMETRY, Detection(min_area_px=7), {"note": "x"}))
        loaded = load_checkpoint(path)
        assert loaded.model.config == config
        assert loaded.detection.min_area_px == 7 and loaded.metadata == {"note": "x"}
        with torch.inference_mode():
            assert torch.equal(loaded.model.frame_logits(frames), logits)


def test_unshuffle_folds_pixels_into_channels_and_back_without_loss():
    x = torch.arange(2 * 3 * 8 * 12, dtype=torch.float32).reshape(2, 3, 8, 12)
    folded = space_to_depth(x, 2, 4)
    assert folded.shape == (2, 24, 4, 3)
    assert torch.equal(folded[0, :8, 0, 0], x[0, 0, :2, :4].reshape(-1))  # one 2×4 block
    assert torch.equal(depth_to_space(folded, 2, 4), x)


def test_bad_checkpoints_and_configs_are_named_in_the_error(tmp_path):
    with pytest.raises(FileNotFoundError, match="nothing.pt"):
        load_checkpoint(tmp_path / "nothing.pt")
    foreign = tmp_path / "foreign.pt"
    torch.save({"format": "something-else"}, foreign)
    with pytest.raises(ValueError, match="foreign.pt.*format"):
        load_checkpoint(foreign)
    unknown = tmp_path / "unknown.pt"
    save_checkpoint(unknown, Checkpoint(UNet(V2_SMALL), GEOMETRY, Detection()))
    data = torch.load(unknown, weights_only=True)
    data["config"]["colour"] = "blue"
    torch.save(data, unknown)
    with pytest.raises(ValueError, match="unknown.pt.*'config'.*colour"):
        load_checkpoint(unknown)
    with pytest.raises(ValueError, match="input_size"):
        UNetConfig(levels=4, input_size=100)
    with pytest.raises(ValueError, match="channels"):
        UNetConfig(levels=2, input_size=64, channels=(8, 16))
    with pytest.raises(ValueError, match="exclude"):
        UNetConfig(levels=2, input_size=64, stem_channels=4, unshuffle_rows=2)
    with pytest.raises(ValueError, match="--channels"):
        TrainSettings(channels="16,x").check()


def test_onnx_runtime_and_torch_give_the_same_logits_for_both_shipped_models():
    simulator = _core.UltrasoundSimulator(_core.Phantom.from_file(str(DEFAULT_PHANTOM)))
    image = simulator.simulate(*simulator.place_on_oracle_path(0.4, 3.0))["image"]
    for path in (SHIPPED_MODEL, PREDECESSOR):
        checkpoint = load_checkpoint(path)
        onnx, eager = Segmenter(checkpoint), Segmenter(checkpoint, backend="torch")
        assert onnx.backend == "onnxruntime" and eager.backend == "torch"
        (onnx_logits, onnx_state), (torch_logits, torch_state) = onnx.outputs(image), eager.outputs(image)
        assert onnx_logits.shape == (onnx.roi_rows, 256)
        np.testing.assert_allclose(onnx_logits, torch_logits, atol=2e-3)
        if torch_state is not None:
            np.testing.assert_allclose(onnx_state, torch_state, atol=2e-3)
        assert onnx.segment(image).found == eager.segment(image).found
    assert load_checkpoint(PREDECESSOR).model.state is None  # robdvt-unet-1 still loads


def _logit(p: float) -> float:
    return float(np.log(p / (1 - p)))


def test_detection_keeps_the_component_with_most_probability_mass_and_rejects_specks():
    logits = np.full((160, 256), -8.0, dtype=np.float32)
    logits[40:50, 100:120] = _logit(0.95)   # 200 px: the vein
    logits[80:95, 30:45] = _logit(0.55)     # 225 px, but a weak blob
    logits[10:12, 10:12] = 8.0              # 4 px speck
    detection = Detection(threshold=0.5, min_area_px=12, min_confidence=0.6)
    result = segmentation_of(logits, None, detection, (256, 256))
    assert result.found and result.area_px == 200 and result.confidence == pytest.approx(0.95)
    assert result.mask.shape == (256, 256) and result.mask[40:50, 100:120].all()
    assert np.allclose(result.centroid_px, [44.5, 109.5]) and result.state == "open"
    speck = np.full_like(logits, -8.0)
    speck[10:13, 10:13] = 8.0               # 9 px < min_area_px
    assert not segmentation_of(speck, None, detection, (256, 256)).found
    faint = np.full_like(logits, -8.0)
    faint[40:50, 100:120] = _logit(0.55)    # mean probability below min_confidence
    result = segmentation_of(faint, None, detection, (256, 256))
    assert not result.found and not result.mask.any() and result.confidence == pytest.approx(0.55)
    assert result.state == "absent" and result.state_probability is None  # no state head


def test_the_state_head_accepts_faint_slivers_rejects_what_it_calls_closed_and_names_the_state():
    sliver = np.full((160, 256), -8.0, dtype=np.float32)
    sliver[50:52, 90:160] = _logit(0.55)    # a faint 2-row sliver of 140 px
    candidate = vein_candidate(sliver, 0.5)
    assert candidate.area_px == 140
    detection = Detection(min_area_px=12, min_confidence=0.6, head_accept=0.7, head_reject=0.3)
    says_sliver = np.log(np.array([0.05, 0.85, 0.05, 0.05]))
    says_closed = np.log(np.array([0.05, 0.05, 0.8, 0.1]))
    says_absent = np.log(np.array([0.02, 0.08, 0.1, 0.8]))
    result = segmentation_of(sliver, says_sliver, detection, (256, 256))
    assert result.found and result.state == "sliver"
    assert result.state_probability == pytest.approx([0.05, 0.85, 0.05, 0.05])
    result = segmentation_of(sliver, says_closed, detection, (256, 256))
    assert not result.found and result.state == "closed"
    assert segmentation_of(sliver, says_absent, detection, (256, 256)).state == "absent"
    strong = np.where(sliver > -8.0, 4.0, -8.0).astype(np.float32)  # confident pixels
    assert accept(vein_candidate(strong, 0.5), np.array([0.4, 0.3, 0.2, 0.1]), detection)
    assert not accept(vein_candidate(strong, 0.5), np.array([0.1, 0.1, 0.6, 0.2]), detection)
    # The temperature scales the logits before the softmax.
    hot = segmentation_of(sliver, says_sliver, Detection(state_temperature=1e6), (256, 256))
    assert hot.state_probability == pytest.approx([0.25] * 4, abs=1e-5)


def test_ground_truth_lumen_states():
    assert lumen_state(900, True, 0.9) == "open"
    assert lumen_state(60, True, 0.07) == "sliver"
    assert lumen_state(60, False, 0.2) == "sliver"   # partly in view at the image edge
    assert lumen_state(0, True, 0.0) == "closed"
    assert lumen_state(0, False, 0.0) == "absent"


def test_temperature_fit_recovers_the_temperature_that_made_the_labels():
    rng = np.random.default_rng(4)
    logits = rng.normal(0.0, 3.0, (6000, 4))
    tempered = np.exp(logits / 2.0)
    probability = tempered / tempered.sum(axis=1, keepdims=True)
    labels = np.array([rng.choice(4, p=p) for p in probability])
    # 6000 draws pin the likelihood's minimum to well within 10 % of the true 2.0.
    assert fit_temperature(logits, labels) == pytest.approx(2.0, rel=0.1)


def _score(truth: str, state: str, closed: float) -> FrameScore:
    return FrameScore(False, False, 0.0, 0.0, None, False, 5.0, False, 1.0, 0.0, truth, state, closed)


def test_state_summary_counts_confusions_and_the_calibration_of_p_closed():
    scores = ([_score("closed", "closed", 0.95)] * 9 + [_score("absent", "closed", 0.95)]
              + [_score("absent", "absent", 0.05)] * 10)
    summary = state_summary(scores)
    assert summary["confusion"]["absent"]["closed"] == 1 and summary["confusion"]["closed"]["closed"] == 9
    assert summary["accuracy"] == pytest.approx(19 / 20)
    # Bin 0.9–1.0: p 0.95, 90 % closed; bin 0.0–0.1: p 0.05, 0 % closed.
    assert summary["closed_ece"] == pytest.approx(0.5 * 0.05 + 0.5 * 0.05)
    assert summary["closed_brier"] == pytest.approx((9 * 0.05**2 + 0.95**2 + 10 * 0.05**2) / 20)


def test_compression_ramps_reach_the_collapses_asked_for_and_close_the_lumen(tmp_path):
    spec = _core.load_phantom_spec(str(DEFAULT_PHANTOM))
    simulator = _core.UltrasoundSimulator(_core.Phantom.from_file(str(DEFAULT_PHANTOM)))
    collapses = np.array([0.3, 0.8, 0.95, 1.1])
    forces = ramp_forces(simulator, spec["vein"]["collapse_force"], 0.3, 0.004, collapses)
    reached = []
    for force in forces:
        frame = simulator.simulate(*simulator.place_on_oracle_path(0.3, float(force), 0.004))
        reached.append(frame["vein"]["collapse"])
    reached = np.array(reached)
    # w, read at 1 N, grows a little with the indentation: the collapse lands up to 5 % above
    # the target (measured 1–4 %), never below it.
    target = np.minimum(collapses, 1.0)
    assert np.all(reached >= target - 1e-6) and np.allclose(reached, target, rtol=0.05), reached
    assert frame["mask_pixels"] == 0 and frame["vein"]["visible"]  # past closing: "closed"
    write_placement_dataset(DEFAULT_PHANTOM, "ramps", 32, tmp_path / "ramps", seed=5, progress=False)
    write_placement_dataset(DEFAULT_PHANTOM, "out_of_view", 16, tmp_path / "away", seed=5,
                            progress=False)
    ramps = state_index(load_frame_set(tmp_path / "ramps", progress=False))
    away = state_index(load_frame_set(tmp_path / "away", progress=False))
    counts = np.bincount(ramps, minlength=4)
    # Half of each ramp is drawn where the lumen is a sliver or just closed (thrombosed sites
    # stay open): a quarter of the frames at least are slivers, some are closed.
    assert counts[LUMEN_STATES.index("sliver")] >= 8 and counts[LUMEN_STATES.index("closed")] >= 1, counts
    # Out of view by 30–45 mm laterally; on a tilted flank the vein can still show (labels
    # follow the mask, so such a frame is labelled by what is in it).
    assert np.mean(away == LUMEN_STATES.index("absent")) >= 0.75, away
    with pytest.raises(ValueError, match="kind"):
        write_placement_dataset(DEFAULT_PHANTOM, "sideways", 4, tmp_path / "x", seed=1)
    with pytest.raises(ValueError, match="ramps: need at least one sample, got 0"):
        write_placement_dataset(DEFAULT_PHANTOM, "ramps", 0, tmp_path / "x", seed=1)
    with pytest.raises(FileNotFoundError, match="nowhere.yaml: phantom spec not found"):
        write_dataset(tmp_path / "nowhere.yaml", 4, tmp_path / "x")


def test_the_loss_does_not_let_a_missed_sliver_vanish():
    target = torch.zeros(2, 1, 160, 256)
    target[0, 0, 50, 90:160] = 1.0                      # a 1-row sliver of 70 px
    target[1, 0, 40:70, 100:140] = 1.0                  # a round lumen of 1200 px
    states = torch.tensor([LUMEN_STATES.index("sliver"), LUMEN_STATES.index("open")])
    perfect = torch.where(target > 0, 8.0, -8.0)
    sliver_missed = perfect.clone()
    sliver_missed[0] = -8.0
    lumen_half_missed = perfect.clone()
    lumen_half_missed[1, 0, 40:55] = -8.0               # 600 px of the round lumen missed
    perfect_loss = loss_function(perfect, target, None, states)
    # Missing the 70-pixel sliver costs more than missing 600 pixels of a round lumen.
    assert (loss_function(sliver_missed, target, None, states) - perfect_loss
            > loss_function(lumen_half_missed, target, None, states) - perfect_loss)


def test_training_on_tiny_data_lowers_the_loss_and_writes_a_reproducible_record(tmp_path):
    settings = TrainSettings(train_n=48, ramp_n=16, out_of_view_n=16, val_n=16, val_ramp_n=16,
                             val_out_of_view_n=0, data_seed=11, val_seed=12, epochs=14,
                             batch_size=8, channels="4,8,8", levels=2, input_rows=64,
                             roi_rows=128, threads=2)
    out = tmp_path / "tiny.pt"
    metadata = train(settings, out, cache=tmp_path / "cache", progress=False)
    losses = [epoch["train_loss"] for epoch in metadata["history"]]
    assert len(losses) == 14
    # 0.69 of the first epoch's loss measured on an AMD EPYC; 6 epochs gave 0.80 there (below
    # 0.8 on an Intel Xeon: torch's float results differ between CPUs).
    assert losses[-1] < 0.8 * losses[0], losses
    record = json.loads(out.with_suffix(".json").read_text())
    assert record["command"].startswith(f"robdvt seg train --out {out} --train-n 48 --ramp-n 16")
    assert record["training_frames"] == 80 and record["settings"]["data_seed"] == 11
    assert sum(record["training_states"].values()) == 80
    assert record["phantom_seeds_shared_by_training_and_validation"] == 0
    assert set(record["training_phantom_seeds"]) >= load_frame_set(
        tmp_path / "cache" / "train-seed11-n48", progress=False).phantom_seeds
    loaded = load_checkpoint(out)
    assert loaded.metadata["training_phantom_seeds"] == record["training_phantom_seeds"]
    assert loaded.model.state is not None and loaded.detection.state_temperature > 0
    # The record's command line parses back to the same settings.
    args = build_parser().parse_args(shlex.split(record["command"])[1:])
    assert TrainSettings(**{key: getattr(args, key) for key in asdict(settings)}) == settings
    with pytest.raises(ValueError, match="below row 40"):
        check_roi(load_frame_set(tmp_path / "cache" / "train-seed11-n48", progress=False), 40,
                  "training set")


def test_shipped_model_is_small_documented_and_segments_fresh_random_frames(tmp_path):
    assert SHIPPED_MODEL.stat().st_size <= 5e6
    record = json.loads(SHIPPED_MODEL.with_suffix(".json").read_text())
    assert record["command"].startswith("robdvt seg train --out models/segmentation/unet.pt")
    assert record["settings"] == asdict(TrainSettings())  # `robdvt seg train` defaults rebuild it
    # Fresh sets of seeds training never used: us-dataset frames and compression ramps.
    write_dataset(DEFAULT_PHANTOM, 48, tmp_path / "us", randomized=True, seed=90210, progress=False)
    write_placement_dataset(DEFAULT_PHANTOM, "ramps", 96, tmp_path / "ramps", seed=90210,
                            progress=False)
    segmenter = Segmenter(SHIPPED_MODEL)
    dice = {"us": [], "ramps": []}
    found_absent = {"us": [], "ramps": []}
    slivers_found, states = [], []
    for name in ("us", "ramps"):
        frames = load_frame_set(tmp_path / name, progress=False)
        assert not frames.phantom_seeds & set(record["training_phantom_seeds"])
        for image, mask, truth, sample in zip(frames.images, frames.masks > 0, state_index(frames),
                                              frames.records):
            result = segmenter.segment(image)
            states.append((LUMEN_STATES[truth], result.state))
            if mask.any():
                dice[name].append(2.0 * (result.mask & mask).sum() / (result.mask.sum() + mask.sum()))
                if 0.1 <= sample["lumen_area_mm2"] / sample["rest_area_mm2"] < 0.25:
                    slivers_found.append(result.found)
            else:
                found_absent[name].append(result.found)
    # us-dataset frames (force log-uniform, few slivers): the bound of the predecessor's test.
    assert len(dice["us"]) >= 24 and np.mean(dice["us"]) >= 0.85, dice["us"]
    assert sum(found_absent["us"]) <= 0.05 * len(found_absent["us"]) + 1, found_absent["us"]
    # Ramps: lumens 10–25 % open (2–4 rows) are found mostly (benchmark: 0.89 over 20 phantoms;
    # here 6 phantoms: 12 of 18; the predecessor found 0.21–0.31), and most closed veins are
    # reported closed. A vein just closed is where a lumen is wrongly reported (benchmark: 6.8 %
    # of ramp frames without one).
    assert sum(found_absent["ramps"]) <= 0.25 * len(found_absent["ramps"]), found_absent["ramps"]
    assert len(slivers_found) >= 10 and np.mean(slivers_found) >= 0.5, slivers_found
    closed = [state for truth, state in states if truth == "closed"]
    assert len(closed) >= 10 and closed.count("closed") >= 0.75 * len(closed), closed


def test_seg_eval_reports_every_metric_the_issue_names(tmp_path):
    out = tmp_path / "eval.json"
    assert main(["seg", "eval", "--phantom", str(DEFAULT_PHANTOM), "--n", "10", "--json", str(out),
                 "--seed", "3", "--ramps", "1", "--out-of-view", "2"]) == 0
    report = json.loads(out.read_text())
    for key in ("dice", "iou", "centroid_err_mm", "detection_rate", "false_positive_rate",
                "infer_ms_p50", "infer_ms_p99", "artery_as_vein"):
        assert report[key] is not None, key
    assert report["frames"] == 10 and report["present"] + report["absent"] == 10
    ramps = report["ramps"]
    assert ramps["frames"] == 22 + 2
    assert [b["open_fraction"] for b in ramps["by_open_fraction"]] == [
        [0.0, 0.1], [0.1, 0.25], [0.25, 0.5], [0.5, 1.01]]
    assert ramps["by_open_fraction"][1]["present"] >= 2
    states = report["all"]["states"]
    assert sum(sum(row.values()) for row in states["confusion"].values()) == 34
    assert states["confusion"]["absent"]["absent"] + states["confusion"]["absent"]["closed"] >= 1
    assert 0.0 <= states["closed_ece"] <= 1.0 and states["closed_reliability"]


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
    lc.subscribe(channels.VESSEL_OBS, lambda channel, data: observations.append(vessel_obs_t.decode(data)))
    service = VesselService(Segmenter(SHIPPED_MODEL), lc)
    black = np.zeros((256, 256), dtype=np.uint8)
    for index in (0, 1, 2, 4):  # index 3 never sent: a frame lost in transport
        lc.publish(channels.US_FRAME, _frame(index, black, position, quaternion, in_contact=False))
    lc.publish(channels.US_FRAME, _frame(5, frame["image"], position, quaternion))
    service.drain(0.1)
    message = service.process_pending()
    assert service.process_pending() is None  # nothing queued behind the newest frame
    assert message is not None and message.frame_index == 5 and message.utime == 5000
    assert service.stats.received == 5 and service.stats.dropped == 4 and service.stats.missed == 1
    assert message.dropped == 4
    assert message.found and message.lumen_state == "open" and message.rate_divisor == 1
    assert sum(message.state_probability) == pytest.approx(1.0)
    assert message.state_probability[0] == max(message.state_probability)
    truth = np.asarray(frame["mask_centroid_b"])
    assert np.linalg.norm(np.asarray(message.centroid_b) - truth) < 0.5e-3
    geometry = _core.UltrasoundGeometry.from_dict(GEOMETRY)
    assert np.allclose(message.centroid_b, geometry.pixel_to_base(
        position, quaternion, [message.centroid_px[0]], [message.centroid_px[1]])[0])
    assert abs(message.lumen_area_mm2 - frame["mask_area"] * 1e6) < 0.2 * frame["mask_area"] * 1e6
    assert list(message.orientation) == list(quaternion)
    # A black (no contact) frame is answered without the network, and a frame of another
    # geometry is rejected, not segmented.
    lc.publish(channels.US_FRAME, _frame(6, black, position, quaternion, in_contact=False))
    service.drain(0.1)
    no_contact = service.process_pending()
    assert no_contact.found is False and no_contact.lumen_state == "no_contact"
    assert list(no_contact.state_probability) == [0.0] * 4
    lc.publish(channels.US_FRAME, _frame(7, np.zeros((128, 256), dtype=np.uint8), position, quaternion))
    service.drain(0.1)
    assert service.process_pending() is None and service.stats.rejected == 1
    service.drain(0.1)
    assert [obs.frame_index for obs in observations] == [5, 6]
    assert service.stats.summary()["states"] == {"open": 1, "no_contact": 1}


def test_service_at_rate_k_segments_only_every_kth_frame_and_states_k():
    simulator = _core.UltrasoundSimulator(_core.Phantom.from_file(str(DEFAULT_PHANTOM)))
    position, quaternion = simulator.place_on_oracle_path(0.3, 1.0)
    image = simulator.simulate(position, quaternion)["image"]
    lc = lcm.LCM("memq://")
    with pytest.raises(ValueError, match="--rate"):
        VesselService(Segmenter(SHIPPED_MODEL), lc, rate=0)
    service = VesselService(Segmenter(SHIPPED_MODEL), lc, rate=3)
    answered = []
    for index in range(10):
        lc.publish(channels.US_FRAME, _frame(index, image, position, quaternion))
        service.drain(0.1)
        message = service.process_pending()
        if message is not None:
            answered.append(message)
    assert [m.frame_index for m in answered] == [0, 3, 6, 9]
    assert all(m.rate_divisor == 3 and m.found for m in answered)
    assert service.stats.skipped_by_rate == 6 and service.stats.dropped == 0
    summary = service.stats.summary()
    assert summary["skipped_by_rate"] == 6 and summary["processed"] == 4
    assert 0.0 < summary["cpu_share"] <= 2.5  # process CPU over wall time, at most the cores


def test_torch_engine_serves_the_state_head_too():
    model = UNet(V2_SMALL).eval()
    roi = np.random.default_rng(0).random((1, 1, 64, 256), dtype=np.float32)
    logits, state = TorchModel(model)(roi)
    onnx_logits, onnx_state = OnnxRuntimeModel(model, (64, 256))(roi)
    assert logits.shape == (1, 1, 64, 256) and state.shape == (1, 4)
    np.testing.assert_allclose(onnx_logits, logits, atol=1e-4)
    np.testing.assert_allclose(onnx_state, state, atol=1e-4)

"""Segmentation v3: the UNet and its checkpoints, every vein, the artery and the shadow from one
frame's probabilities, the tracker's pulse and target, frames of another depth preset, training,
the shipped model on benchmark phantoms, `seg eval`, and the newest-frame service (LCM's
in-process memq:// provider: no network)."""

from __future__ import annotations

import json
import shlex
from dataclasses import asdict

import lcm
import numpy as np
import pytest
import torch
from robdvt._core import channels
from robdvt_lcm import us_frame_t

from robdvt import _core
from robdvt.cli import build_parser, main
from robdvt.runtime.controller_process import DEFAULT_PHANTOM
from robdvt.segmentation import model as model_module
from robdvt.segmentation.commands import PREDECESSOR, SHIPPED_MODEL
from robdvt.segmentation.data import load_frame_set
from robdvt.segmentation.model import (
    OUTSIDE_ROI_LOGIT,
    SEGMENT_CLASSES,
    Checkpoint,
    Detection,
    OnnxRuntimeModel,
    UNet,
    UNetConfig,
    depth_to_space,
    load_checkpoint,
    onnx_cache_path,
    save_checkpoint,
    space_to_depth,
)
from robdvt.segmentation.segmenter import Segmenter, TorchModel, segmentation_of
from robdvt.segmentation.serve import VesselService
from robdvt.segmentation.tracking import VesselTracker
from robdvt.segmentation.train import TrainSettings, check_roi, loss_function, train
from robdvt.sim import randomize
from robdvt.sim.images import to_model_rows

GEOMETRY = {"width": 256, "height": 256, "footprint": 0.0375, "depth": 0.055}
SMALL = UNetConfig(base_channels=4, levels=2, input_size=256, input_rows=64, roi_rows=64,
                   channels=(4, 8, 8), unshuffle_rows=2, unshuffle_cols=4, classes=4)
VEIN, WALLS, ARTERY, SHADOW = range(4)


def test_unet_keeps_the_frame_size_and_checkpoints_round_trip(tmp_path):
    torch.manual_seed(0)
    for config in (UNetConfig(base_channels=4, levels=3, input_size=64, input_rows=128), SMALL):
        model = UNet(config).eval()
        frames = torch.rand(2, 1, 256, 256)
        with torch.inference_mode():
            logits = model.frame_logits(frames)
        assert logits.shape == (2, config.classes, 256, 256)
        if config.roi_rows:  # rows below the ROI are "certainly not vein"
            assert torch.all(logits[..., config.roi_rows:, :] == OUTSIDE_ROI_LOGIT)
        path = tmp_path / "unet.pt"
        save_checkpoint(path, Checkpoint(model, GEOMETRY, Detection(min_area_px=7), {"note": "x"}))
        loaded = load_checkpoint(path)
        assert loaded.model.config == config
        assert loaded.detection.min_area_px == 7 and loaded.metadata == {"note": "x"}
        with torch.inference_mode():
            assert torch.equal(loaded.model.frame_logits(frames), logits)
    assert load_checkpoint(PREDECESSOR).model.config.classes == 1  # v2 (robdvt-unet-2) loads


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
    save_checkpoint(unknown, Checkpoint(UNet(SMALL), GEOMETRY, Detection()))
    data = torch.load(unknown, weights_only=True)
    data["config"]["colour"] = "blue"
    torch.save(data, unknown)
    with pytest.raises(ValueError, match="unknown.pt.*'config'.*colour"):
        load_checkpoint(unknown)
    with pytest.raises(ValueError, match="input_size"):
        UNetConfig(levels=4, input_size=100)
    with pytest.raises(ValueError, match="classes 5"):
        UNetConfig(classes=5)
    with pytest.raises(ValueError, match="--channels"):
        TrainSettings(channels="16,x").check()


def _probabilities(rows: int = 160) -> np.ndarray:
    return np.zeros((len(SEGMENT_CLASSES), rows, 256), dtype=np.float32)


def test_every_vein_the_artery_and_the_shadow_from_one_frames_probabilities():
    p = _probabilities()
    p[VEIN, 40:52, 100:124] = 0.95      # a round vein, near the centre
    p[VEIN, 46:49, 150:190] = 0.9       # a flat one, right: a sliver
    p[WALLS, 43:51, 148:192] = 0.6      # ... beside its coapted walls
    p[ARTERY, 60:74, 200:214] = 0.95    # the artery
    p[WALLS, 90:93, 20:40] = 0.9        # coapted walls alone: a closed vein
    p[VEIN, 120:122, 200:203] = 0.95    # a 6-pixel speck: noise
    p[SHADOW, :, 230:256] = 0.9         # the right edge uncoupled
    result = segmentation_of(p, Detection(min_area_px=12, min_confidence=0.5), (256, 256))
    assert [v.state for v in result.veins] == ["closed", "open", "sliver"]  # left to right
    closed, round_vein, sliver = result.veins
    assert closed.area_px == 0 and closed.mask.sum() == 3 * 20
    assert round_vein.area_px == 12 * 24
    np.testing.assert_allclose(round_vein.centroid_px, [45.5, 111.5])
    assert result.artery is not None and result.artery.area_px == 14 * 14
    np.testing.assert_allclose(result.artery.centroid_px, [66.5, 206.5])
    assert result.artery.artery_share > 0.9 and round_vein.artery_share == 0.0
    assert result.coupling_quality == pytest.approx(230 / 256)
    assert sliver.coupling == 1.0 and result.shadow_columns[240] and not result.shadow_columns[100]
    # The target vein is the one nearest the image's centre column; found is false when closed.
    result.choose_target(127.5)
    assert result.target == 1 and result.found and result.area_px == 12 * 24
    result.choose_target(30.0)
    assert result.state == "closed" and not result.found and result.centroid_px is None


def test_frames_of_another_depth_preset_are_segmented_in_their_own_pixels():
    deep = _core.UltrasoundGeometry(depth=0.07)
    model = _core.UltrasoundGeometry()
    image = np.zeros((256, 256), dtype=np.uint8)
    image[100:110] = 200  # 27.3–30.1 mm deep in a 70 mm frame
    resampled = to_model_rows(image, deep, model)
    rows = np.flatnonzero(resampled[:, 0] > 100)
    assert rows[0] * model.row_spacing == pytest.approx(100 * deep.row_spacing, abs=0.4e-3)
    assert resampled.shape == (256, 256)
    shallow = _core.UltrasoundGeometry(depth=0.04)
    assert not to_model_rows(image, shallow, model)[200:].any()  # padded below 40 mm
    p = _probabilities(256)
    p[VEIN, 127:140, 100:120] = 0.95
    result = segmentation_of(p, Detection(), (256, 256), scale=deep.row_spacing / model.row_spacing)
    (vein,) = result.veins
    assert vein.centroid_px[0] * deep.row_spacing == pytest.approx(133 * model.row_spacing, abs=1e-4)
    assert vein.mask.shape == (256, 256)


def test_the_tracker_tells_the_artery_by_its_pulse_and_keeps_the_target_vein():
    tracker = VesselTracker()
    detection = Detection(min_area_px=12, min_confidence=0.5)
    for k in range(40):
        t = k / 15.0
        p = _probabilities()
        radius = 7 + round(1.2 * np.sin(2 * np.pi * 1.2 * t))  # ±17 % in radius, 72 bpm
        p[VEIN, 60 - radius:60 + radius, 100 - radius:100 + radius] = 0.52
        p[ARTERY, 60 - radius:60 + radius, 100 - radius:100 + radius] = 0.45  # share ≈ ½
        p[VEIN, 40:52, 170:190] = 0.95     # a steady vein off the centre line
        p[VEIN, 40:50, 30:42] = 0.95       # another one
        result = tracker.update(segmentation_of(p, detection, (256, 256)), t, 2.0)
    assert result.artery is not None and result.artery.centroid_px[1] == pytest.approx(99.5)
    assert [round(v.centroid_px[1]) for v in result.veins] == [36, 180]
    assert result.target_vein.centroid_px[1] == pytest.approx(179.5)  # nearest the centre
    # The target stays on the vein followed, even when another is now nearer the centre.
    p = _probabilities()
    p[VEIN, 40:52, 170:190] = 0.95
    p[VEIN, 40:50, 120:132] = 0.95
    result = tracker.update(segmentation_of(p, detection, (256, 256)), 3.0, 2.0)
    assert result.target_vein.centroid_px[1] == pytest.approx(179.5)


def test_the_loss_does_not_let_a_missed_sliver_vanish():
    target = torch.zeros(2, 4, 64, 256)
    target[0, VEIN, 30:32, 100:135] = 1   # a 70-pixel sliver
    target[1, VEIN, 20:44, 100:150] = 1   # a 1200-pixel lumen
    good = torch.where(target > 0, 8.0, -8.0)
    sliver_missed = good.clone()
    sliver_missed[0, VEIN, 30:32, 100:135] = -8.0
    lumen_half_missed = good.clone()
    lumen_half_missed[1, VEIN, 20:44, 100:125] = -8.0
    perfect = loss_function(good, target)
    assert loss_function(sliver_missed, target) - perfect > loss_function(lumen_half_missed, target) - perfect


def test_training_on_tiny_data_lowers_the_loss_and_writes_a_reproducible_record(tmp_path):
    settings = TrainSettings(train_n=64, val_n=16, data_seed=11, val_seed=12, epochs=12,
                             batch_size=8, channels="4,8,8", levels=2, input_rows=192,
                             roi_rows=192, threads=1, init="", learning_rate=1e-2)  # a body of its own
    # One intra-op thread: on 2 cores shared with another pytest worker a second one only spins
    # (about 5× the CPU for the same losses).
    out = tmp_path / "tiny.pt"
    metadata = train(settings, out, cache=tmp_path / "cache", progress=False)
    losses = [epoch["train_loss"] for epoch in metadata["history"]]
    assert len(losses) == 12
    assert losses[-1] < 0.8 * losses[0], losses
    record = json.loads(out.with_suffix(".json").read_text())
    assert record["command"].startswith(f"robdvt seg train --out {out} --train-n 64 --val-n 16")
    assert record["training_frames"] == 64 and record["settings"]["data_seed"] == 11
    assert record["phantom_seeds_shared_by_training_and_validation"] == 0
    frames = load_frame_set(tmp_path / "cache" / "train-v3-seed11-n64", progress=False)
    assert set(record["training_phantom_seeds"]) == frames.phantom_seeds
    assert load_checkpoint(out).model.config.classes == 4
    # The record's command line parses back to the same settings.
    args = build_parser().parse_args(shlex.split(record["command"])[1:])
    assert TrainSettings(**{key: getattr(args, key) for key in asdict(settings)}) == settings
    with pytest.raises(ValueError, match="below row 40"):
        check_roi(frames, 40, "training set")


def test_the_training_data_is_disjoint_from_the_benchmark_phantoms():
    # Drawn from streams of their own, the training phantoms and the first draws of the exam's
    # and the segmentation benchmark's streams share no phantom (the benchmarks also skip any
    # that would: bench/phantoms.py).
    record = json.loads(SHIPPED_MODEL.with_suffix(".json").read_text())
    training = set(record["training_phantom_seeds"])
    for stream in (randomize.BENCH_STREAM, randomize.SEGMENTATION_STREAM):
        drawn = {randomize.bench_phantom(k, stream=stream)[1]["seed"] for k in range(30)}
        assert not training & drawn, stream


def test_seg_eval_reports_every_metric_the_issue_names(tmp_path):
    out = tmp_path / "eval.json"
    assert main(["seg", "eval", "--n", "12", "--json", str(out), "--seed", "3",
                 "--random-phantoms", "2", "--picture", str(tmp_path / "eval.png")]) == 0
    report = json.loads(out.read_text())
    assert report["frames"] == 24 and len(report["phantoms"]) == 2
    for key in ("dice", "detection_rate", "centroid_err_mm"):
        assert report["veins"][key] is not None, key
    assert [b["open_fraction"] for b in report["veins"]["by_open_fraction"]] == [
        [0.0, 0.1], [0.1, 0.25], [0.25, 0.5], [0.5, 1.01]]
    for key in ("artery_as_vein", "vein_as_artery", "frames_with_artery"):
        assert key in report["confusion"]
    assert report["infer_ms_p50"] > 0 and report["infer_ms_p99"] >= report["infer_ms_p50"]
    assert report["by_variant"] and (tmp_path / "eval.png").stat().st_size > 1000
    with pytest.raises(SystemExit) as stopped:
        main(["seg", "eval", "--n", "0", "--json", str(out)])
    assert stopped.value.code == 2


def _frame(index: int, image: np.ndarray, position, quaternion, in_contact: bool = True,
           depth: float = GEOMETRY["depth"]) -> bytes:
    message = us_frame_t()
    message.utime = 1000 * index
    message.index = index
    message.width, message.height = image.shape[1], image.shape[0]
    message.footprint, message.depth = GEOMETRY["footprint"], depth
    message.position = list(position)
    message.orientation = list(quaternion)
    message.force = 3.0
    message.in_contact = in_contact
    message.image_size = image.size
    message.image = image.tobytes()
    return message.encode()


def test_service_resamples_a_deeper_preset_and_reports_the_vein_where_it_is():
    spec = _core.load_phantom_spec(str(DEFAULT_PHANTOM))
    spec["ultrasound"] = {"depth": 0.07, "gain_db": 3.0}
    phantom = randomize.phantom_from_spec(spec)
    simulator = _core.UltrasoundSimulator(phantom)
    assert simulator.geometry.depth == 0.07
    position, quaternion = simulator.place_on_oracle_path(0.3, 1.0)
    frame = simulator.simulate(position, quaternion)
    lc = lcm.LCM("memq://")
    service = VesselService(Segmenter(SHIPPED_MODEL), lc)
    lc.publish(channels.US_FRAME, _frame(0, frame["image"], position, quaternion, depth=0.07))
    service.drain(0.1)
    message = service.process_pending()
    assert message.found
    assert np.linalg.norm(np.asarray(message.centroid_b) - frame["vein"]["center_b"]) < 1.0e-3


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


def test_onnx_runtime_and_torch_give_the_same_probabilities():
    model = UNet(SMALL).eval()
    roi = np.random.default_rng(0).random((1, 1, 64, 256), dtype=np.float32)
    logits, _ = TorchModel(model)(roi)
    onnx_logits, _ = OnnxRuntimeModel(model, (64, 256))(roi)
    assert logits.shape == (1, 4, 64, 256)
    np.testing.assert_allclose(onnx_logits, logits, atol=2e-3)
    image = (np.random.default_rng(1).random((256, 256)) * 255).astype(np.uint8)
    checkpoint = load_checkpoint(SHIPPED_MODEL)
    onnx, eager = Segmenter(checkpoint), Segmenter(checkpoint, backend="torch")
    np.testing.assert_allclose(onnx.probabilities(image), eager.probabilities(image), atol=2e-3)


def test_the_exported_onnx_graph_is_kept_beside_its_checkpoint_and_rebuilt_when_stale_or_damaged(
        tmp_path, monkeypatch):
    """seg serve starts on a graph exported once per checkpoint (the export is most of its
    start-up): a retrained checkpoint at the same path or a damaged cache is exported again."""
    path = tmp_path / "small.pt"
    torch.manual_seed(0)
    model = UNet(SMALL).eval()
    save_checkpoint(path, Checkpoint(model, GEOMETRY, Detection()))
    image = (np.random.default_rng(2).random((256, 256)) * 255).astype(np.uint8)
    first = Segmenter(path).probabilities(image)
    cache = onnx_cache_path(path)
    assert cache.is_file()
    exports = []
    export = model_module.onnx_graph
    monkeypatch.setattr(model_module, "onnx_graph",
                        lambda *args: exports.append(args) or export(*args))

    np.testing.assert_array_equal(Segmenter(path).probabilities(image), first)
    assert exports == []  # read from the cache

    def agrees_with_torch() -> np.ndarray:
        probabilities = Segmenter(path).probabilities(image)
        eager = Segmenter(path, backend="torch").probabilities(image)
        np.testing.assert_allclose(probabilities, eager, atol=2e-3)
        return probabilities

    with torch.no_grad():
        model.head.bias.fill_(0.0)  # retrained: p ≈ 0.5 where it was ≈ 0.02
    save_checkpoint(path, Checkpoint(model, GEOMETRY, Detection()))
    assert np.abs(agrees_with_torch() - first).min() > 0.1
    assert len(exports) == 1

    damaged = bytearray(cache.read_bytes())
    damaged[-200] ^= 0xFF  # a weight of the graph
    cache.write_bytes(bytes(damaged))
    agrees_with_torch()
    assert len(exports) == 2
    agrees_with_torch()
    assert len(exports) == 2  # the cache was replaced by a whole one

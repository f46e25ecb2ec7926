"""bench/phantoms.py, every benchmark's phantom draws: reproducible by (stream, k) alone, distinct,
never a UNet training phantom, and an arm the robot cannot reach is skipped naming why."""

from __future__ import annotations

from robdvt.bench import phantoms


def test_a_draw_depends_on_its_stream_and_index_alone():
    exam = phantoms.STREAMS["exam"]
    assert phantoms.phantom_spec(exam, 3) == phantoms.phantom_spec(exam, 3)
    assert phantoms.phantom_spec(exam, 3) != phantoms.phantom_spec(exam, 4)
    assert phantoms.phantom_spec(exam, 3) != phantoms.phantom_spec(phantoms.STREAMS["plan"], 3)
    assert len(set(phantoms.STREAMS.values())) == len(phantoms.STREAMS)


def test_an_unreachable_arm_is_skipped_naming_the_joint_and_the_rest_are_unseen():
    drawn, skipped = phantoms.bench_phantoms(phantoms.STREAMS["exam"], 3)
    # Draw 0 of the randomiser with variants puts the path beyond joint 6's range.
    assert [p.k for p in drawn] == [1, 2, 3]
    assert list(skipped) == [0] and "unreachable" in skipped[0] and "joint 6" in skipped[0]
    assert phantoms.unreachable_reason(drawn[2].spec) is None
    seeds = phantoms.training_phantom_seeds()
    assert seeds and not {p.spec["seed"] for p in drawn} & seeds


def test_a_kept_draw_with_another_noise_seed_differs_only_there():
    phantom = phantoms.bench_phantoms(phantoms.STREAMS["plan"], 1)[0][0]
    assert phantom.yaml() == phantom.yaml()
    noisy = phantom.yaml(noise_seed=90_003)
    assert "noise_seed: 90003" in noisy
    assert noisy.replace("noise_seed: 90003", "") == phantom.yaml().replace(
        f"noise_seed: {phantom.spec['sensors']['noise_seed']}", "")

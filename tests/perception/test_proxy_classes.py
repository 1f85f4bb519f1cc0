from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from forkful.perception.proxy_classes import (
    InseparableError,
    OnnxClassifier,
    ProxyClassLearner,
)
from forkful.perception.segmentation import PerceptionError

COCO = ["person", "bicycle", "car", "bottle", "wine glass", "cup", "fork", "knife", "spoon",
        "bowl", "banana", "apple", "orange", "sports ball", "toothbrush", "cell phone",
        "remote", "scissors", "vase", "dining table"]


def _scores(rng: np.random.Generator, strong: dict[str, float], n: int = 50) -> np.ndarray:
    x = rng.uniform(0.0, 0.12, (n, len(COCO)))  # background chatter on every class
    for name, level in strong.items():
        x[:, COCO.index(name)] = np.clip(rng.normal(level, 0.06, n), 0, 1)
    return x


@pytest.fixture(scope="module")
def observations() -> dict[str, np.ndarray]:
    rng = np.random.default_rng(0)
    return {
        "mug": _scores(rng, {"cup": 0.8, "bowl": 0.25}),  # an intuitive class
        "marker": _scores(rng, {"toothbrush": 0.4, "remote": 0.3}),  # a non-intuitive proxy
        "can": _scores(rng, {"bottle": 0.5, "cup": 0.5}),  # only a combination separates it
        "bottle": _scores(rng, {"bottle": 0.75, "vase": 0.3}),
        "tennis ball": _scores(rng, {"sports ball": 0.85, "orange": 0.35}),
        "tv remote": _scores(rng, {"remote": 0.7, "cell phone": 0.35}),
    }


def test_the_thesis_cases(observations: dict[str, np.ndarray]) -> None:
    learner = ProxyClassLearner(COCO)
    sig = learner.fit(observations)
    assert sig["mug"].classes == ("cup",)
    assert sig["marker"].classes == ("toothbrush",)
    assert sig["tennis ball"].classes == ("sports ball",)
    assert set(sig["can"].classes) == {"bottle", "cup"}  # neither alone will do
    assert all(s.margin > 0 for s in sig.values())
    learner.require_all()


def test_identify_new_detections(observations: dict[str, np.ndarray]) -> None:
    learner = ProxyClassLearner(COCO)
    learner.fit(observations)
    rng = np.random.default_rng(9)
    for name, strong in [("can", {"bottle": 0.5, "cup": 0.5}), ("marker", {"toothbrush": 0.4}),
                         ("mug", {"cup": 0.8})]:
        found = learner.identify(_scores(rng, strong, n=1)[0])
        assert found.object == name and found.margin > 0
    nothing = learner.identify(np.full(len(COCO), 0.05))
    assert nothing.object is None


def test_twins_are_reported_as_inseparable() -> None:
    rng = np.random.default_rng(1)
    learner = ProxyClassLearner(COCO)
    learner.fit({"red ball": _scores(rng, {"apple": 0.5}), "red ball twin":
                 _scores(rng, {"apple": 0.5}), "mug": _scores(rng, {"cup": 0.8})})
    assert "mug" in learner.signatures
    with pytest.raises(InseparableError, match="red ball cannot be told from red ball twin"):
        learner.require_all()


def _tiny_onnx(path: Path, classes: int) -> None:
    """A real ONNX model, built here: mean colour -> linear -> softmax over classes."""
    import onnx
    from onnx import TensorProto, helper, numpy_helper

    weights = np.zeros((classes, 3), np.float32)
    weights[0] = [8.0, -4.0, -4.0]  # red
    weights[1] = [-4.0, -4.0, 8.0]  # blue
    graph = helper.make_graph(
        [helper.make_node("GlobalAveragePool", ["image"], ["pooled"]),
         helper.make_node("Flatten", ["pooled"], ["flat"]),
         helper.make_node("Gemm", ["flat", "W", "b"], ["logits"], transB=1),
         helper.make_node("Softmax", ["logits"], ["scores"], axis=1)],
        "tiny", [helper.make_tensor_value_info("image", TensorProto.FLOAT, [1, 3, 8, 8])],
        [helper.make_tensor_value_info("scores", TensorProto.FLOAT, [1, classes])],
        [numpy_helper.from_array(weights, "W"),
         numpy_helper.from_array(np.zeros(classes, np.float32), "b")])
    model = helper.make_model(graph, opset_imports=[helper.make_opsetid("", 13)])
    model.ir_version = 8
    onnx.checker.check_model(model)
    onnx.save(model, str(path))


def test_onnx_model_through_opencv_dnn(tmp_path: Path) -> None:
    names = ["apple", "blueberry", "other"]
    _tiny_onnx(tmp_path / "tiny.onnx", len(names))
    clf = OnnxClassifier(tmp_path / "tiny.onnx", names, input_size=(8, 8))
    red = np.zeros((32, 32, 3), np.uint8)
    red[..., 2] = 220  # BGR
    blue = np.zeros((32, 32, 3), np.uint8)
    blue[..., 0] = 220
    assert names[int(np.argmax(clf.scores(red)))] == "apple"
    assert names[int(np.argmax(clf.scores(blue)))] == "blueberry"
    assert clf.scores(red).sum() == pytest.approx(1.0, abs=1e-5)
    with pytest.raises(PerceptionError, match="downloads no weights"):
        OnnxClassifier(tmp_path / "missing.onnx", names)
    with pytest.raises(PerceptionError, match="3 scores for 2 class names"):
        OnnxClassifier(tmp_path / "tiny.onnx", names[:2], (8, 8)).scores(red)


# Quartile tables of detector scores (q1, q3) on each object's 4 strongest classes, over
# 24 classes. Scales differ by two orders of magnitude, and the lower tails overlap:
# every object also scores on some of its neighbours' classes.
QUARTILES = {
    "marker": {0: (0.004, 0.008), 1: (0.005, 0.009), 2: (0.003, 0.006), 3: (0.004, 0.007)},
    "spoon": {3: (0.6, 0.85), 4: (0.55, 0.8), 5: (0.5, 0.75), 6: (0.6, 0.9)},
    "cup": {6: (0.2, 0.3), 7: (0.25, 0.35), 8: (0.2, 0.32), 9: (0.18, 0.3)},
    "plate": {9: (0.05, 0.09), 10: (0.06, 0.1), 11: (0.05, 0.08), 12: (0.07, 0.11)},
    "fork": {12: (0.3, 0.5), 13: (0.35, 0.55), 14: (0.3, 0.45), 15: (0.32, 0.5)},
    "napkin": {15: (0.013, 0.02), 16: (0.014, 0.021), 17: (0.013, 0.019), 18: (0.013, 0.02)},
    "bowl": {18: (0.4, 0.7), 19: (0.45, 0.75), 20: (0.4, 0.65), 21: (0.42, 0.7)},
    "glass": {21: (0.09, 0.13), 22: (0.1, 0.14), 23: (0.09, 0.12), 0: (0.08, 0.11)},
}
N_CLASSES = 24


def _draw(rng: np.random.Generator, obj: str, n: int) -> np.ndarray:
    """Score vectors of ``obj``: its strong classes with the table's quartiles (normal
    about the middle, IQR as given), a faint floor elsewhere, and cross-talk in the next
    object's classes, up into that object's lower tail (overlapping tails)."""
    x = rng.uniform(0.0, 0.002, size=(n, N_CLASSES))
    objects = list(QUARTILES)
    neighbour = QUARTILES[objects[(objects.index(obj) + 1) % len(objects)]]
    for k, (q1, _) in neighbour.items():
        x[:, k] = np.maximum(x[:, k], rng.uniform(0.2, 0.6, n) * q1)
    for k, (q1, q3) in QUARTILES[obj].items():
        mid, sigma = (q1 + q3) / 2, (q3 - q1) / 1.349
        x[:, k] = np.clip(rng.normal(mid, sigma, n), 0, 1)
    return x


def test_identification_is_calibrated_across_scales() -> None:
    rng = np.random.default_rng(7)
    names = [f"class_{i}" for i in range(N_CLASSES)]
    train = {obj: _draw(rng, obj, 60) for obj in QUARTILES}
    learner = ProxyClassLearner(names)
    learner.fit(train)
    assert not learner.unresolved, learner.unresolved
    thresholds = [s.threshold for s in learner.signatures.values()]
    assert max(thresholds) / min(thresholds) > 50  # two orders of magnitude apart
    for obj in QUARTILES:
        held_out = _draw(rng, obj, 200)
        right = sum(learner.identify(v).object == obj for v in held_out)
        assert right / len(held_out) >= 0.95, (obj, right)


# Tables built like the thesis's Table 2.1 (withheld from this repository's copy): seven
# everyday objects, each with its four strongest detector classes and their five-number
# summaries (min, lower quartile, median, upper quartile, max), once for a Faster R-CNN
# and once for a YOLO. Classes overlap between objects (a can scores as both bottle and
# cup, a mug as cup and bowl), lower tails are long (min far under the lower quartile),
# and YOLO's scores are lower and more skewed. Every other COCO class scores near zero.
FASTER_RCNN = {
    "mug": {"cup": (0.20, 0.62, 0.78, 0.90, 0.99), "bowl": (0.01, 0.10, 0.22, 0.35, 0.70),
            "vase": (0.0, 0.02, 0.05, 0.10, 0.30), "wine glass": (0.0, 0.01, 0.03, 0.06, 0.2)},
    "can": {"bottle": (0.05, 0.30, 0.45, 0.58, 0.85), "cup": (0.08, 0.32, 0.46, 0.60, 0.88),
            "vase": (0.0, 0.03, 0.08, 0.15, 0.40), "remote": (0.0, 0.01, 0.02, 0.05, 0.2)},
    "bottle": {"bottle": (0.20, 0.62, 0.76, 0.87, 0.98), "vase": (0.0, 0.12, 0.25, 0.38, 0.7),
               "cup": (0.0, 0.02, 0.05, 0.10, 0.30), "wine glass": (0.0, 0.02, 0.05, 0.1, 0.3)},
    "marker": {"toothbrush": (0.02, 0.25, 0.38, 0.50, 0.80),
               "remote": (0.01, 0.15, 0.28, 0.40, 0.70),
               "knife": (0.0, 0.03, 0.07, 0.14, 0.4), "scissors": (0.0, 0.01, 0.03, 0.06, 0.2)},
    "tv remote": {"remote": (0.10, 0.55, 0.70, 0.82, 0.97),
                  "cell phone": (0.01, 0.20, 0.33, 0.45, 0.75),
                  "toothbrush": (0.0, 0.02, 0.05, 0.10, 0.3),
                  "knife": (0.0, 0.01, 0.03, 0.06, 0.2)},
    "spoon": {"spoon": (0.10, 0.50, 0.66, 0.78, 0.96), "fork": (0.01, 0.15, 0.28, 0.40, 0.7),
              "knife": (0.0, 0.08, 0.16, 0.26, 0.6), "toothbrush": (0.0, 0.02, 0.05, 0.1, 0.3)},
    "tennis ball": {"sports ball": (0.15, 0.65, 0.80, 0.90, 0.99),
                    "orange": (0.01, 0.18, 0.32, 0.45, 0.75),
                    "apple": (0.0, 0.05, 0.12, 0.22, 0.5),
                    "banana": (0.0, 0.01, 0.02, 0.05, 0.15)},
}
YOLO = {obj: {c: (0.0, 0.75 * q1, 0.9 * q2, q3, top)  # longer lower tails, lower middles
              for c, (_, q1, q2, q3, top) in classes.items()}
        for obj, classes in FASTER_RCNN.items()}
COCO80 = COCO + [f"coco_{k}" for k in range(80 - len(COCO))]


def _through_quartiles(rng: np.random.Generator, table: dict, obj: str, n: int) -> np.ndarray:
    """Score vectors of ``obj``: each listed class drawn through its five numbers by a
    piecewise-linear inverse CDF, every other class near zero."""
    x = rng.uniform(0.0, 0.01, (n, len(COCO80)))
    for name, five in table[obj].items():
        x[:, COCO80.index(name)] = np.interp(rng.uniform(0, 1, n), [0, .25, .5, .75, 1], five)
    return x


@pytest.mark.parametrize("table", [FASTER_RCNN, YOLO], ids=["faster_rcnn", "yolo"])
def test_identification_uses_the_whole_signature(table: dict) -> None:
    """Issue 30, finding 9: on tables like Table 2.1, trained on 25 vectors an object,
    the quartile-threshold rule named the right object for 78 % (Faster R-CNN) and 89 %
    (YOLO) of held-out vectors. The whole signature's likelihood: at least 95 % for every
    object, and never worse than the threshold rule."""
    rng = np.random.default_rng(11)
    learner = ProxyClassLearner(COCO80)
    learner.fit({obj: _through_quartiles(rng, table, obj, 25) for obj in table})
    index = {c: i for i, c in enumerate(COCO80)}
    rates, rule = {}, {}
    for obj in table:
        held_out = _through_quartiles(rng, table, obj, 400)
        rates[obj] = np.mean([learner.identify(v).object == obj for v in held_out])
        # the threshold rule alone: the best normalised signature score wins
        rule[obj] = np.mean([max(learner.signatures.values(), key=lambda s: learner.normalised(
            float(np.min(v[[index[c] for c in s.classes]])), s)).object == obj
            for v in held_out])
    print({"whole signature": rates, "threshold rule": rule})
    assert min(rates.values()) >= 0.95, rates
    assert np.mean(list(rates.values())) >= np.mean(list(rule.values()))

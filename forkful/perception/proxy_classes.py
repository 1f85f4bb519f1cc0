"""Proxy classes: recognise novel objects with a detector trained on other classes
(thesis section 2.4).

A COCO detector has no "marker" class, but a marker consistently looks like a
"toothbrush" more than anything else in the room. A proxy class for an object is a
class the object triggers more strongly than every other object in the environment.
Where no single class does it, the smallest combination does: a can "looks like"
both a bottle and a cup, so it is scored by the weaker of the two.

"Consistently more strongly" is measured over many score vectors per object (many
images, many poses). The object's lower quartile of the signature score must exceed
every other object's upper quartile. The gap between them is the margin, and its
middle is the threshold.

The signature explains; it does not identify. A threshold rule throws information
away: an object's own vectors fall under its lower quartile a quarter of the time, and
the other listed classes say more. :meth:`ProxyClassLearner.identify` therefore names
the object with every object's whole signature: a per-class likelihood over every class
some object scores on strongly, each a kernel density of that object's own scores
(Gaussian kernels, Scott's bandwidth, so the long lower tails of real detector scores
are kept as they are), multiplied across classes: a naive Bayes with equal priors. A
detection is nothing the learner knows when it is both below even its rival's upper
quartile on the winner's proxy classes and less likely under the winner than any of
the winner's own training vectors, by as much again as their median is above the
lowest.

Detectors are pluggable (:class:`Detector`); :class:`OnnxClassifier` runs an ONNX
model from a path the user gives through OpenCV's DNN module. Nothing is downloaded.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from itertools import combinations
from pathlib import Path
from typing import Protocol

import cv2
import numpy as np

from forkful.perception.segmentation import PerceptionError


class Detector(Protocol):
    """Anything that scores an image crop over a fixed list of class names."""

    class_names: list[str]

    def scores(self, image: np.ndarray) -> np.ndarray:
        """A score per class name, (len(class_names),)."""
        ...


@dataclass(frozen=True)
class Signature:
    """How one object is recognised: its proxy classes, threshold and margin."""

    object: str
    classes: tuple[str, ...]
    threshold: float
    margin: float  # own lower quartile minus the strongest rival's upper quartile
    rival: str  # the object that comes closest


@dataclass(frozen=True)
class Identification:
    object: str | None  # None: not like any known object
    score: float  # the winner's signature score: 0 at its threshold, 1 at its own lower
    # quartile, -1 at its rival's upper one (no signature: 1 typical, 0 the unfamiliar bound)
    margin: float  # the winner's log-likelihood lead over the runner-up [nats] (confidence)


#: Below this normalised score (:meth:`ProxyClassLearner.normalised`: -1 is the rival's
#: upper quartile) a detection is nothing the learner knows.
UNFAMILIAR = -1.0


MIN_BANDWIDTH = 0.003  # [score] floor of a kernel's width (a class that is always ~0)
KERNELS = 256  # training vectors an object's densities keep at most (evenly chosen)


class InseparableError(PerceptionError):
    """No combination of classes tells some objects apart; the message names them."""


class ProxyClassLearner:
    """Learns a :class:`Signature` per known object from detector score vectors."""

    def __init__(self, class_names: Sequence[str], max_classes: int = 3,
                 candidates: int = 8) -> None:
        self.class_names = list(class_names)
        self.max_classes = max_classes
        self.candidates = candidates  # strongest classes per object tried in combinations
        self.signatures: dict[str, Signature] = {}
        self.unresolved: dict[str, str] = {}
        self._columns = np.zeros(0, int)  # the classes the likelihood looks at
        self._objects: list[str] = []
        self._train: list[np.ndarray] = []  # per object: (m, columns) scores
        self._bandwidth = np.zeros((0, 0))  # (objects, columns)
        self._typical = self._bound = np.zeros(0)  # per object: median and lowest LL

    def _signature_scores(self, x: np.ndarray, idx: tuple[int, ...]) -> np.ndarray:
        return x[:, list(idx)].min(axis=1)  # looks like all of them: the weakest counts

    def fit(self, observations: Mapping[str, np.ndarray]) -> dict[str, Signature]:
        """``observations[object]`` is (m, n_classes) scores of that object in m images."""
        if len(observations) < 2:
            raise PerceptionError("proxy classes tell objects apart: give at least two")
        data = {k: np.asarray(v, dtype=float) for k, v in observations.items()}
        for name, x in data.items():
            if x.ndim != 2 or x.shape[1] != len(self.class_names) or len(x) < 4:
                raise PerceptionError(f"{name}: need (m >= 4, {len(self.class_names)}) scores, "
                                      f"got {x.shape}")
        self.signatures, self.unresolved = {}, {}
        for name, x in data.items():
            strongest = np.argsort(-np.median(x, axis=0))[: self.candidates]
            best: Signature | None = None
            closest = (-np.inf, "", ())
            for size in range(1, self.max_classes + 1):
                for idx in combinations(sorted(strongest), size):
                    own = np.quantile(self._signature_scores(x, idx), 0.25)
                    rivals = {other: np.quantile(self._signature_scores(y, idx), 0.75)
                              for other, y in data.items() if other != name}
                    rival = max(rivals, key=rivals.get)
                    margin = float(own - rivals[rival])
                    if margin > closest[0]:
                        closest = (margin, rival, idx)
                    if margin > 0 and (best is None or margin > best.margin):
                        best = Signature(name, tuple(self.class_names[i] for i in idx),
                                         float(own + rivals[rival]) / 2, margin, rival)
                if best is not None:
                    break  # the smallest combination that works
            if best is None:
                margin, rival, idx = closest
                self.unresolved[name] = (
                    f"{name} cannot be told from {rival}: the best classes "
                    f"({', '.join(self.class_names[i] for i in idx)}) leave them overlapping "
                    f"by {-margin:.3f}")
            else:
                self.signatures[name] = best
        self._fit_likelihood(data)
        return self.signatures

    def _fit_likelihood(self, data: Mapping[str, np.ndarray]) -> None:
        """Per object and class, a kernel density of its scores over every object's
        strongest classes; each object's own log-likelihoods set its typical and
        unfamiliar marks."""
        self._objects = list(data)
        self._columns = np.array(sorted({int(i) for x in data.values()
                                         for i in np.argsort(-np.median(x, axis=0))
                                         [: self.candidates]}))
        self._train = [x[np.linspace(0, len(x) - 1, min(len(x), KERNELS)).astype(int)]
                       [:, self._columns] for x in data.values()]
        self._bandwidth = np.array([np.maximum(1.06 * z.std(axis=0, ddof=1) * len(z) ** -0.2,
                                               MIN_BANDWIDTH) for z in self._train])
        own = [self._log_likelihood(x)[:, k] for k, x in enumerate(data.values())]
        self._typical = np.array([np.median(o) for o in own])
        # below the lowest own vector by as much again as the median is above it
        self._bound = np.array([o.min() - (np.median(o) - o.min()) for o in own])

    def _log_likelihood(self, x: np.ndarray) -> np.ndarray:
        """(m, objects) log-likelihoods of score vectors x (m, n_classes)."""
        z = np.asarray(x, dtype=float)[:, self._columns]
        out = np.empty((len(z), len(self._objects)))
        for k, (train, h) in enumerate(zip(self._train, self._bandwidth, strict=True)):
            d = (z[:, None, :] - train[None]) / h  # (m, n_train, columns)
            density = np.exp(-0.5 * d ** 2).mean(axis=1) / (h * np.sqrt(2 * np.pi))
            out[:, k] = np.log(density + 1e-300).sum(axis=1)
        return out

    def require_all(self) -> None:
        """Raise :class:`InseparableError` listing every object without a signature."""
        if self.unresolved:
            raise InseparableError("; ".join(self.unresolved.values()))

    @staticmethod
    def normalised(raw: float, s: Signature) -> float:
        """A signature's score on its own scale: 0 at its threshold, +1 at the object's
        own lower quartile, -1 at its rival's upper quartile.

        Objects' thresholds differ by orders of magnitude (0.006 against 0.77), so raw
        "score − threshold" differences cannot be compared across signatures."""
        return (raw - s.threshold) / (s.margin / 2)

    def identify(self, scores: np.ndarray) -> Identification:
        """Which known object one detection's score vector is, and how confidently: the
        most likely object under the whole signatures (see the module)."""
        if not self._objects:
            raise PerceptionError("fit() first: no object is known")
        x = np.asarray(scores, dtype=float).reshape(1, -1)
        if x.shape[1] != len(self.class_names):
            raise PerceptionError(f"a detection needs {len(self.class_names)} scores")
        ll = self._log_likelihood(x)[0]
        order = np.argsort(-ll)
        k = int(order[0])
        runner = float(ll[order[1]]) if len(order) > 1 else -np.inf
        typical = float((ll[k] - self._bound[k])
                        / max(self._typical[k] - self._bound[k], 1e-9))
        score, known = typical, typical >= 0  # as likely as the object's own vectors
        signature = self.signatures.get(self._objects[k])
        if signature is not None:  # or it shows the object's proxy classes
            index = {c: i for i, c in enumerate(self.class_names)}
            raw = self._signature_scores(x, tuple(index[c] for c in signature.classes))[0]
            score = self.normalised(float(raw), signature)
            known = known or score > UNFAMILIAR
        return Identification(self._objects[k] if known else None, score,
                              float(ll[k] - runner))


class OnnxClassifier:
    """A user-supplied ONNX model run through OpenCV DNN: image crop -> class scores.

    The model takes a (1, 3, H, W) float blob (RGB scaled to [0, 1]) and returns (1, C)
    scores for ``class_names``.
    """

    def __init__(self, path: str | Path, class_names: Sequence[str],
                 input_size: tuple[int, int] = (224, 224)) -> None:
        path = Path(path)
        if not path.is_file():
            raise PerceptionError(f"no ONNX model at {path}; Forkful downloads no weights, "
                                  "give the path of a model you have")
        try:
            self.net = cv2.dnn.readNetFromONNX(str(path))
        except cv2.error as exc:
            raise PerceptionError(f"OpenCV cannot load {path} as ONNX: {exc}") from None
        self.class_names = list(class_names)
        self.input_size = input_size

    def scores(self, image: np.ndarray) -> np.ndarray:
        blob = cv2.dnn.blobFromImage(image, 1 / 255.0, self.input_size, swapRB=True)
        self.net.setInput(blob)
        out = np.asarray(self.net.forward(), dtype=float).reshape(-1)
        if out.size != len(self.class_names):
            raise PerceptionError(f"the model gives {out.size} scores for "
                                  f"{len(self.class_names)} class names")
        return out

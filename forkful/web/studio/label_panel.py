"""The studio's answer panel: the simulation check, Success / Failure, and the failure
interval marked on the timeline.

The buttons stay disabled while the shown proposal is still being checked in
simulation. An unsafe proposal shows its reason. "Mark start / end at the playhead"
sets the interval from the replay's time slider (or type seconds into the empty from / to
fields), and the marked piece of the proposal's tool path is drawn thick and orange in the
3D view. The marked interval goes with a Failure answer, in the demonstration's own times.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
import viser

from forkful.errors import ForkfulError
from forkful.server.auth.tokens import TokenInfo
from forkful.server.schemas.core import LabelCreate, ProposalPublic, SessionPublic
from forkful.web.studio.markdown import escape
from forkful.web.studio.scene import PathView

if TYPE_CHECKING:
    from forkful.web.studio.studio_view import StudioView, Target


class LabelPanel:
    def __init__(self, server: Target, studio: StudioView) -> None:
        self.server, self.studio = server, studio
        gui = server.gui
        self.safety = gui.add_markdown("")
        self.success = gui.add_button("Success", color="green")
        self.failure = gui.add_button("Failure", color="red")
        with gui.add_folder("Failed between (s)"):
            # Text, not numbers: empty until someone marks (a 0 read as a mark at 0 s).
            self.fail_from = gui.add_text("from", initial_value="",
                                          hint="seconds into the replay; empty: no mark")
            self.fail_to = gui.add_text("to", initial_value="",
                                        hint="seconds into the replay; empty: no mark")
            self.mark_from = gui.add_button("Mark start at the playhead")
            self.mark_to = gui.add_button("Mark end at the playhead")
            self.mark_clear = gui.add_button("Clear the mark")
        self.marked: PathView | None = None
        access = studio.access

        def shown() -> int | None:
            return studio.session.id if studio.session is not None else None

        def answering(action):  # only who may answer the shown session
            return access.gated("session", action, session=shown, refused=self.reset_mark)

        self.mark_from.on_click(answering(lambda _: self.mark("from")))
        self.mark_to.on_click(answering(lambda _: self.mark("to")))
        self.mark_clear.on_click(answering(lambda _: self.mark("clear")))
        self.fail_from.on_update(answering(lambda _: self.draw_mark()))
        self.fail_to.on_update(answering(lambda _: self.draw_mark()))
        self.success.on_click(answering(lambda token: self.label(True, token)))
        self.failure.on_click(answering(lambda token: self.label(False, token)))

    def update(self, s: SessionPublic | None, shown: ProposalPublic | None) -> None:
        """Buttons and the safety text for the session now drawn (None: nothing to answer)."""
        cur = s.current_proposal if s is not None else None
        checking = cur is not None and cur.safety == "checking"
        ready = s is not None and s.state == "active" and cur is not None and not checking
        self.success.disabled = self.failure.disabled = not ready
        self.safety.content = "" if s is None else self.safety_text(s, shown)
        self.draw_mark()

    @staticmethod
    def safety_text(s: SessionPublic, shown: ProposalPublic | None) -> str:
        """The current proposal's simulation check, and the simulation failures so far."""
        lines = []
        cur = s.current_proposal
        if cur is not None and cur.safety == "checking":
            lines.append("… **Checking this proposal in simulation** (limits, speed, "
                         "collisions) before you are asked.")
        elif cur is not None and cur.safety == "safe":
            lines.append("✓ Passed the simulation check.")
        elif cur is not None and cur.safety == "unsafe" and shown is not None:
            lines.append(f"✗ **Unsafe in simulation:** {escape(shown.safety_reason)}")
        if s.model_note:
            lines.append(f"*Model note: {escape(s.model_note)}.*")
        for p in s.history:
            if p.reason == "simulation":
                lines.append(f"✗ δ = {p.delta:g} failed in simulation: {escape(p.safety_reason)}")
        return "  \n".join(lines)

    @staticmethod
    def _seconds(field: viser.GuiTextHandle) -> float | None:
        """A from / to field's seconds; None when empty or not a number."""
        try:
            value = float(str(field.value).strip().rstrip("s").strip())
        except ValueError:
            return None
        return value if np.isfinite(value) and value >= 0.0 else None

    def interval(self) -> tuple[float, float] | None:
        """The marked interval [s] into the replay, or None (nothing, or not from < to)."""
        t0, t1 = self._seconds(self.fail_from), self._seconds(self.fail_to)
        return (t0, t1) if t0 is not None and t1 is not None and t1 > t0 else None

    def _set(self, t0: float | None, t1: float | None) -> None:
        self.fail_from.value = "" if t0 is None else f"{t0:g}"
        self.fail_to.value = "" if t1 is None else f"{t1:g}"

    def mark(self, which: str) -> None:
        """Mark where the replay failed: ``from`` / ``to`` the playhead, or ``clear``."""
        with self.studio.lock:
            t = round(float(self.studio.timeline.value), 2)
            t0, t1 = self._seconds(self.fail_from), self._seconds(self.fail_to)
            if which == "clear":
                t0 = t1 = None
            elif which == "from":
                t0, t1 = t, (t if t1 is None or t1 < t else t1)
            else:
                t0, t1 = (t if t0 is None or t0 > t else t0), t
            self._set(t0, t1)
            self.draw_mark()

    def draw_mark(self) -> None:
        """The marked interval as a thick piece of the shown proposal's tool path."""
        if self.marked is not None:
            self.marked.remove()
            self.marked = None
        marked = self.interval()
        path, demo = self.studio.shown_tool_path, self.studio.demo_samples
        if path is None or demo is None or marked is None:
            return
        t0, t1 = marked
        inside = (demo[0] >= t0) & (demo[0] <= t1)
        if inside.sum() >= 2:
            self.marked = PathView(self.server, "/paths/marked", np.asarray(path)[inside],
                                   "marked", thickness=0.012)

    def reset_mark(self) -> None:
        """Put back a mark changed by a client that may not answer."""
        with self.studio.lock:
            self._set(None, None)
            self.draw_mark()

    def label(self, success: bool, token: TokenInfo | None = None) -> None:
        """What the Success / Failure buttons do: label the current proposal, with the
        token of whoever pressed it."""
        st = self.studio
        with st.lock:
            s = st.session
            if s is None or s.current_proposal is None:
                return
            if token is not None:  # the session written is the one checked, under the lock
                try:  # (the shown one may have changed since the button's first check)
                    token.require_session(s.id)
                except ForkfulError as exc:
                    st.message.content = f"Not recorded: {escape(exc)}"
                    return
            marked = self.interval()
            start = float(st.service.get_demonstration(s.demonstration_id).times[0])
            intervals = ([[start + marked[0], start + marked[1]]]
                         if not success and marked is not None else None)
            try:
                st.service.label(s.id, s.current_proposal.n,
                                 LabelCreate(success=success, failure_intervals=intervals),
                                 token_id=token.id if token is not None else None,
                                 reason="teacher")
                st.message.content = (f"Recorded {'success' if success else 'failure'} "
                                      f"for δ = {s.current_proposal.delta:g}.")
            except ForkfulError as exc:
                st.message.content = f"Could not record the label: {escape(exc)}"
            self._set(None, None)
            st.refresh(force=True)

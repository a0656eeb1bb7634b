"""The Logs pane: what the recorder writes now, the shown vehicle's recorded flights (newest
first, each a download, its flight report, its CSV export and, for a flight, its survey's thermal
map and roof table; the browser's cookie is its token), a fleet's summary of each vehicle's newest
flight, and the recovery of the logs a stopped station left unfinished."""

from __future__ import annotations

import time
from pathlib import Path

from groundstation.service.api.models import JobOut, LogOut
from groundstation.service.ui.cockpit import Cockpit, Now
from protocols.messages import RecorderStatus


class LogsPane:
    def __init__(self, cockpit: Cockpit) -> None:
        self.cockpit = cockpit
        gui = cockpit.gui
        with gui.add_folder("Logs"):
            self.recording = gui.add_markdown("")
            self.logs = gui.add_markdown("no flight recorded yet")
            self.fleet = gui.add_markdown("[Fleet summary](/api/v1/fleet/report) of each vehicle's newest flight",
                                          visible=len(cockpit.api.vehicles) > 1)
            self.recover = gui.add_button("Recover unfinished logs", visible=False,  # (no lease needed: no vehicle)
                                          hint="copy what each unfinished log holds into a new finished file")
            self.work = gui.add_markdown("")  # a long recovery's progress
        self._this_run: frozenset[str] = frozenset()  # the files this run's recorder wrote (some still open)
        self._unfinished: list[str] = []
        self.recover.on_click(lambda _: cockpit.attempt(self._recover))

    def refresh(self) -> None:
        logs = sorted(self.cockpit.api.logs(), key=lambda log: -log.modified_unix_s)
        names = {log.name for log in logs}
        self._unfinished = [log.name for log in logs if not log.finished  # (a killed station's: not the one
                            and log.name not in self._this_run  # being written, nor one recovered already)
                            and log.name.removesuffix(".mcap") + ".recovered.mcap" not in names]
        self.recover.visible = bool(self._unfinished)
        self.logs.content = "  \n".join(self._line(log) for log in logs) or "no flight recorded yet"

    def _line(self, log: LogOut) -> str:
        when = time.strftime("%Y-%m-%d %H:%M", time.localtime(log.modified_unix_s))
        api = self.cockpit.api.link(f"/logs/{log.name}")
        survey = (f"[thermal map]({api}/survey?format=thermal_png) · [roofs]({api}/survey?format=csv) · "
                  if log.flight else "")
        unfinished = " · **unfinished**" if log.name in self._unfinished else ""
        return (f"[{log.name}]({api}) · [report]({api}/report) · [CSV]({api}/export?format=csv) · {survey}"
                f"{log.size_bytes / 1e6:.2f} MB · {when}{unfinished}")

    def _recover(self) -> None:
        def progress(job: JobOut) -> None:
            self.work.content = f"{job.what}: {100 * job.progress:.0f} %"

        try:
            for name in self._unfinished:
                made = self.cockpit.api.recover_log(name, progress)
                self.cockpit.client.add_notification("Log recovered", f"{name}: its whole chunks are in {made.name}",
                                                     color="green", auto_close_seconds=8.0)
        finally:
            self.work.content = ""
        self.refresh()

    def draw(self, now: Now) -> None:
        r: RecorderStatus | None = now.recorder
        self._this_run = frozenset(Path(f).name for f in r.files) if r is not None else frozenset()
        if r is None:
            self.recording.content = "not recording"
        elif r.error:
            self.recording.content = f"<span style='color:red'>**■ {r.error}**</span>"
        else:
            dropped = f" · **{r.dropped} dropped**" if r.dropped else ""
            self.recording.content = f"recording to `{Path(r.file).name}` · {r.written} messages{dropped}"

// Past runs and new ones from them: the catalogue's list (sessions and
// studies, live or ended, after restarts) with a Replay button for each
// session and Restore for one that was stopped or interrupted (a new
// session from its last checkpoint), and Fork here, which starts a
// session from the frame on screen.

import { forkSession, listRuns, replaySession, restoreSession } from "./api.js";

const $ = (id) => document.getElementById(id);

export class Runs {
  // `app` gives `telar` (the viewer's state), `join(id)` and `banner`.
  constructor(app) {
    this.app = app;
  }

  setup() {
    $("runs-refresh").addEventListener("click", () => this.refresh());
    $("fork").addEventListener("click", () => this.fork());
    this.refresh();
  }

  async refresh() {
    $("err-runs").textContent = "";
    let page;
    try {
      page = await listRuns("?limit=20");
    } catch (e) {
      $("err-runs").textContent = `${e.code}: ${e.message}`;
      return;
    }
    const list = $("runs-list");
    list.textContent = "";
    for (const run of page.runs) {
      const li = document.createElement("li");
      li.dataset.id = run.id;
      const what = run.kind === "study" ? `study ${run.name}` : `${run.mode} session`;
      const label = document.createElement("span");
      label.textContent = `${run.id} · ${what} · ${run.status} · ${run.created.replace("T", " ").replace("Z", "")}`;
      li.append(label);
      if (run.kind === "session") {
        const replay = document.createElement("button");
        replay.type = "button";
        replay.className = "replay";
        replay.textContent = "Replay";
        replay.addEventListener("click", () => this.start(run.id, replaySession));
        li.append(" ", replay);
        if (run.status === "stopped" || run.status === "interrupted") {
          const restore = document.createElement("button");
          restore.type = "button";
          restore.className = "restore";
          restore.textContent = "Restore";
          restore.title = "A new live session from its last checkpoint";
          restore.addEventListener("click", () => this.start(run.id, restoreSession));
          li.append(" ", restore);
        }
      }
      list.append(li);
    }
  }

  // A new session from run `id` (`how`: replay or restore), joined.
  async start(id, how) {
    $("err-runs").textContent = "";
    try {
      const s = await how(id);
      this.app.join(s.id);
      this.refresh();
    } catch (e) {
      $("err-runs").textContent = `${id}: ${e.code}: ${e.message}`;
    }
  }

  // A new session from the frame on screen (its step is one the session
  // published, so the server can start from it exactly).
  async fork() {
    const telar = this.app.telar;
    $("err-fork").textContent = "";
    if (!telar.sessionId || telar.lastStep < 0) return;
    try {
      const s = await forkSession(telar.sessionId, telar.lastStep);
      this.app.join(s.id);
      this.refresh();
    } catch (e) {
      $("err-fork").textContent = `${e.field ? e.field + ": " : ""}${e.code}: ${e.message}`;
    }
  }
}

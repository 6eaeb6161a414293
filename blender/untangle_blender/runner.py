# Running the untangle executable on an exported action: the command line, the process (its
# output to files, so that a long run never blocks on a full pipe), and its JSON report.
import json
import os
import shutil
import signal
import subprocess
import tempfile
import time


class RunError(Exception):
    pass


def find_executable(configured):
    """The untangle executable: the add-on preference (an absolute path, or a name looked up on PATH)."""
    name = os.path.expanduser(configured.strip() or "untangle")
    if os.sep in name:
        if os.path.isdir(name):
            raise RunError(f"the untangle executable '{name}' is a folder: set the program's path in the add-on's preferences")
        if os.path.isfile(name) and not os.access(name, os.X_OK):
            raise RunError(f"'{name}' is not executable (chmod +x it, or set another path in the add-on's preferences)")
    path = shutil.which(name)
    if path is None:
        raise RunError(f"the untangle executable '{name}' was not found: set its path in the add-on's preferences")
    return path


def options_arguments(options):
    """The options every command takes, from a dict: fps, substeps, backend, skin, policy."""
    args = ["--animation", "0", "--fps", repr(float(options["fps"])), "--substeps", str(int(options["substeps"])),
            "--backend", options["backend"], "--skin", repr(float(options["skin"]))]
    if options.get("policy"):
        args += ["--policy", options["policy"]]
    return args


class Run:
    """One untangle command on `sent` (a .glb): verb check, solve or repair. Output files in a
    private temporary folder, removed by close()."""

    def __init__(self, executable, verb, options, folder=None):
        self.verb = verb
        self.folder = folder or tempfile.mkdtemp(prefix="untangle-")
        self.sent = os.path.join(self.folder, "action.glb")
        self.received = os.path.join(self.folder, "result.glb")
        self.report_path = os.path.join(self.folder, "report.json")
        args = [executable, verb, self.sent] + options_arguments(options)
        if verb == "check":
            args += ["-o", self.report_path]
        else:
            args += ["-o", self.received, "--report", self.report_path]
        self.args = args
        self.process = None
        self.started = 0.0

    def start(self):
        self._out = open(os.path.join(self.folder, "stdout.txt"), "w")
        self._err = open(os.path.join(self.folder, "stderr.txt"), "w")
        self.started = time.monotonic()
        try:
            # A session of its own: cancelling ends what it started too (a wrapper script's child).
            self.process = subprocess.Popen(self.args, stdout=self._out, stderr=self._err, stdin=subprocess.DEVNULL, start_new_session=True)
        except OSError as e:
            raise RunError(f"cannot run {self.args[0]}: {e.strerror}") from None

    def elapsed(self):
        return time.monotonic() - self.started

    def poll(self):
        """None while running, else the exit code."""
        return self.process.poll()

    def wait(self):
        return self.process.wait()

    def cancel(self):
        if self.process and self.process.poll() is None:
            try:
                os.killpg(self.process.pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
            self.process.wait()

    def result(self):
        """The report (dict) of a finished run. Exit 0 and 1 carry a report (1: collisions found or
        left); any other exit is an error, raised with untangle's own message."""
        self._out.close()
        self._err.close()
        code = self.process.returncode
        if code not in (0, 1):
            with open(os.path.join(self.folder, "stderr.txt"), errors="replace") as f:
                lines = [line.strip() for line in f if line.strip()]
            last = lines[-1] if lines else ""
            if code < 0:
                name = signal.Signals(-code).name if -code in signal.valid_signals() else f"signal {-code}"
                raise RunError(f"untangle {self.verb} was killed by {name}" + (f" (its last words: {last})" if last else ""))
            message = last or f"untangle {self.verb} ended with exit code {code}"
            raise RunError(message[len("untangle: "):] if message.startswith("untangle: ") else message)
        try:
            with open(self.report_path) as f:
                report = json.load(f)
            if not isinstance(report, dict):
                raise ValueError("not a JSON object")
            if self.verb == "check" and not (isinstance(report.get("samples"), int) and isinstance(report.get("collisions"), int)):
                raise ValueError("no samples or collisions in it")
        except (OSError, ValueError) as e:
            raise RunError(f"untangle {self.verb} wrote no readable report ({e})") from None
        return report

    def close(self):
        self.cancel()
        for f in (getattr(self, "_out", None), getattr(self, "_err", None)):
            if f and not f.closed:
                f.close()
        shutil.rmtree(self.folder, ignore_errors=True)

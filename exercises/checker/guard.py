"""The files an answer must leave alone: the checker's code (and the repository's that
it imports), their compiled copies, and exercise 4's record of first predictions.

`Guard` reads them all before the answer runs; `restore()`, after the child is gone,
puts back every byte the answer changed and says which (the verdict is then WRONG).  A
code file the answer created is removed where only the checker keeps files (checker/
and the __pycache__ folders), elsewhere named only: it may be someone's.  The child runs
with -B, so no compiled file has a reason to change meanwhile."""
import os
import re

from exercises.checker import shared

ANSWER = re.compile(r"ex[0-9]+\.py$")
FOLDERS = ("", "machinery", "exercises", os.path.join("exercises", "checker"), "solutions")


def _read(path):
    try:
        with open(path, "rb") as fh:
            return fh.read()
    except OSError:
        return None


def _write(path, data):
    part = path + ".restore"
    with open(part, "wb") as fh:
        fh.write(data)
    os.replace(part, path)


class Guard:
    """The guarded files' bytes now; record: exercise 4's record file (or None)."""

    def __init__(self, record=None, root=shared.ROOT):
        self.record = os.path.abspath(record) if record else None
        self.folders = [os.path.join(root, f) for f in FOLDERS if os.path.isdir(os.path.join(root, f))]
        self.folders += [os.path.join(f, "__pycache__") for f in self.folders
                         if os.path.isdir(os.path.join(f, "__pycache__"))]
        self.bytes = {p: _read(p) for p in self.files()}
        if self.record:
            self.bytes[self.record] = _read(self.record)      # None: there is none yet

    def files(self):
        out = []
        for folder in self.folders:
            try:
                names = os.listdir(folder)
            except OSError:
                continue
            for name in names:
                if (name.endswith((".py", ".pyc", ".pth")) and not
                        (os.path.basename(folder) == "exercises" and ANSWER.match(name))):
                    out.append(os.path.join(folder, name))
        return out

    def original(self, path):
        return self.bytes.get(os.path.abspath(path))

    def restore(self):
        """[(what happened, path), ...] for each guarded file the answer changed, removed or
        created; each put back as it was."""
        found = []
        for path in sorted(set(self.files()) | set(self.bytes)):
            was, now = self.bytes.get(path), _read(path)
            if was == now:
                continue
            try:
                if was is None:
                    folder = os.path.dirname(path)
                    if os.path.basename(folder) in ("__pycache__", "checker"):
                        os.remove(path)
                        found.append(("created", path))
                    else:
                        found.append(("created (remove it)", path))
                else:
                    _write(path, was)
                    found.append(("removed" if now is None else "changed", path))
            except OSError:
                found.append(("could not restore", path))
        return found

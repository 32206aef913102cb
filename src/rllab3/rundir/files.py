"""Safe reads and atomic writes of a run's files: small files read with a size cap, YAML
without aliases (a ~1 kB file of aliases of aliases expands to billions of nodes), writes
through a temporary file and a rename (never half a file); checks of a path before anything
is created."""

from __future__ import annotations

import contextlib
import json
import os
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import yaml

from rllab3.messages import shorten

# config.yaml, summary.json, meta.json and tracking.json are a few kB; one this large is not
# a run's own, and is refused before it is parsed.
MAX_FILE_BYTES = 1 << 20


def read_small_text(path: Path, limit: int = MAX_FILE_BYTES) -> str:
    """The text of a run's small file; ``ValueError`` if it is larger than ``limit`` bytes."""
    with open(path, "rb") as fh:
        data = fh.read(limit + 1)
    if len(data) > limit:
        raise ValueError(f"larger than {limit >> 10} KiB; a run's own file is a few kB")
    return data.decode("utf-8")


def read_json(path: Path) -> Any:
    """A run's JSON file, bounded (:func:`read_small_text`); ``ValueError`` if unreadable."""
    text = read_small_text(path)
    try:
        return json.loads(text)
    except RecursionError:  # "[[[[..." nested past the parser's depth
        raise ValueError("nested too deeply to be a run's file") from None


class RunDirLoader(yaml.SafeLoader):
    """``yaml.safe_load`` (no tags that build Python objects) that also refuses aliases.

    rllab3 never writes an anchor or alias (:class:`_PlainDumper`); a ~1 kB file of aliases
    of aliases expands to billions of nodes once read, which no reader of the config survives.
    """

    def compose_node(self, parent: Any, index: Any) -> Any:
        if self.check_event(yaml.AliasEvent):
            event = self.peek_event()
            raise yaml.composer.ComposerError(
                None,
                None,
                f"an alias (*{event.anchor}), which rllab3 never writes",
                event.start_mark,
            )
        return super().compose_node(parent, index)


def dump_yaml(data: Any, **kwargs: Any) -> str:
    """YAML as rllab3 writes it into run and sweep directories: safe, never an alias."""
    return yaml.dump(data, Dumper=_PlainDumper, **kwargs)


class _PlainDumper(yaml.SafeDumper):
    """``yaml.safe_dump`` that writes a value met twice out twice, never as an alias."""

    def ignore_aliases(self, data: Any) -> bool:
        return True


def read_yaml(path: Path) -> Any:
    """A YAML file of a run directory: bounded (:func:`read_small_text`), safe, no aliases;
    ``ValueError`` (one line) if it is anything else."""
    loader = RunDirLoader(read_small_text(path))
    try:
        return loader.get_single_data()
    except yaml.YAMLError as err:  # a syntax error, an alias, a tag such as !!python/object
        mark = getattr(err, "problem_mark", None)
        where = f" (line {mark.line + 1}, column {mark.column + 1})" if mark else ""
        problem = getattr(err, "problem", None) or type(err).__name__
        raise ValueError(f"not plain YAML: {problem}{where}") from None
    except RecursionError:
        raise ValueError("not plain YAML: nested too deeply to be a run's file") from None
    finally:
        loader.dispose()


# ----------------------------------------------------------------------------- atomic writes
_UMASK = os.umask(0)
os.umask(_UMASK)


def atomic_write_bytes(path: Path, data: bytes) -> None:
    """Write ``data`` to ``path`` through a temporary file and a rename (never half a file)."""
    path = Path(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        os.chmod(tmp, 0o666 & ~_UMASK)  # mkstemp makes 0600; give the usual permissions
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise


def atomic_write_text(path: Path, text: str) -> None:
    atomic_write_bytes(path, text.encode("utf-8"))


def atomic_write_json(path: Path, obj: Any) -> None:
    atomic_write_text(path, json.dumps(obj, indent=2, sort_keys=False, default=str) + "\n")


@contextlib.contextmanager
def atomic_path(path: Path) -> Iterator[Path]:
    """Yield a temporary path next to ``path``; rename it over ``path`` if the block succeeds.

    For writers that insist on a file name (``torch.save``, SB3's ``model.save``). The name is
    unique (``mkstemp``), so two writers never share a temporary file; it keeps ``path``'s
    suffix, which SB3 would otherwise append.
    """
    path = Path(path)
    fd, name = tempfile.mkstemp(
        prefix=f".{path.stem}.", suffix=f".tmp{path.suffix}", dir=path.parent
    )
    os.close(fd)
    tmp = Path(name)
    try:
        yield tmp
        os.chmod(tmp, 0o666 & ~_UMASK)
        os.replace(tmp, path)
    finally:
        # OSError, not only FileNotFoundError: on a read-only or full filesystem the clean-up
        # fails as well, and its error must not replace the one that says why.
        with contextlib.suppress(OSError):
            os.unlink(tmp)


def path_problem(path: Path) -> str | None:
    """Why ``path`` cannot become a directory, found without creating anything: a symbolic
    link on it that loops or leads nowhere, a name too long (None: none of these)."""
    path = Path(path)
    try:
        os.stat(path)  # follows links, as mkdir would
    except FileNotFoundError:
        if os.path.islink(path):
            target = shorten(os.readlink(path))
            return f"{shorten(str(path))}: a symbolic link to {target}, which does not exist"
        return None if path.parent == path else path_problem(path.parent)
    except NotADirectoryError:
        return None  # a file where a directory should be: the callers say which file
    except OSError as err:  # ELOOP, ENAMETOOLONG, EACCES on a component
        return f"{shorten(str(path))}: {err.strerror}"
    return None


def probe_writable(path: Path) -> None:
    """Raise the OSError that creating a directory or file below ``path`` would raise.

    Tried on the nearest existing ancestor with a temporary directory, removed at once: unlike
    ``os.access``, this sees read-only mounts, ``/proc`` and files in place of directories.
    """
    probe = Path(path).absolute()
    while not probe.exists() and probe != probe.parent:
        probe = probe.parent
    try:
        os.rmdir(tempfile.mkdtemp(prefix=".rllab3-probe.", dir=probe))
    except OSError as err:
        raise type(err)(err.errno, err.strerror, str(probe)) from None

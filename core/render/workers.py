"""Tile workers in fresh Python processes: every core, no shared GIL, safe inside Blender.

Why processes: worker *threads* share one GIL, and a tile runs a few thousand NumPy calls
whose Python between the array loops holds it; on two cores the 1080p shaded render of
``scripts/bench_povray.py`` ran 0.9–1.3× faster on two threads than on one, while forked
processes ran 1.7–1.9× faster. Forking is not safe in Blender (a fork of a process whose
other threads may hold locks), so these workers are new interpreters instead:

1. **Start.** ``sys.executable`` (Blender's own Python since 2.91, ``/usr/bin/python3`` for a
   distribution's Blender, the virtual environment's with the ``bpy`` module) runs
   :data:`_BOOT` with ``-I`` (no user site, no environment variables). It imports only this
   ``core`` package — never ``bpy`` or the add-on — under the *same module name* the parent
   uses (``core`` in scripts, ``bl_ext.<repo>.analytic_surfaces.core`` inside Blender: the
   parents are made empty package modules), so what the parent pickles unpickles there.
2. **Plan.** The parent pickles the render plan once per render; each worker receives it
   before its first tile of that render and keeps the last one (its subsets' hierarchies are
   built in the worker as its tiles ask for them).
3. **Tiles.** The parent sends a tile number; the worker traces it with the same code as a
   thread (``Render._trace_tile``) and sends back its rows of every pass image and its counts.
   Each worker is driven by one thread of the parent's pool, which waits on the pipe (a
   blocking read releases the GIL), so progress, cancellation and the UI timer's
   ``Render.advance(0)`` work exactly as with threads.
4. **Stop.** Workers stay alive between renders (starting one costs an interpreter and NumPy's
   import, some 0.1–0.3 s) until :func:`shutdown` (at interpreter exit, and when the add-on is
   unregistered). A worker whose pipe closes exits, so none outlives its parent.

Messages are length-prefixed pickles (:func:`_send`, :func:`_receive`) between the parent and
the children it started; nothing else is read. A worker that fails raises
:class:`WorkerError` in the parent with the worker's traceback or exit status and the end of
its error output: a render never returns half a frame.
"""

import atexit
import contextlib
import mmap
import os
import pickle
import queue
import struct
import subprocess
import sys
import tempfile
import threading
import time
import traceback
import weakref

import numpy as np

#: Seconds a new worker may take to import NumPy and the core and say it is ready.
WORKER_START_TIMEOUT = 60.0

#: Seconds :func:`shutdown` waits for a worker to exit after asking it to, before killing it.
WORKER_EXIT_TIMEOUT = 2.0

#: Bytes of a worker's error output quoted in a :class:`WorkerError`.
ERROR_TAIL_BYTES = 2000

# The package this module belongs to (``core`` or ``bl_ext.<repo>.<extension>.core``) and its
# folder: the worker imports the same package, from the same files, under the same name.
_CORE_NAME = __name__.rsplit(".", 2)[0]
_CORE_DIR = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))

#: What a worker interpreter runs (``python -I -c _BOOT core_name core_dir``): make the core's
#: parent packages importable without running their ``__init__`` (the extension's imports
#: ``bpy``), then serve.
_BOOT = """\
import importlib, os, sys, types
core_name, core_dir = sys.argv[1], sys.argv[2]
parents = core_name.split(".")[:-1]
if not parents:
    sys.path.insert(0, os.path.dirname(core_dir))
for depth in range(1, len(parents) + 1):
    name = ".".join(parents[:depth])
    package = types.ModuleType(name)
    package.__path__ = [os.path.dirname(core_dir)] if depth == len(parents) else []
    sys.modules[name] = package
importlib.import_module(core_name + ".render.workers").serve()
"""

_HEADER = struct.Struct("<Q")

#: Thread-pool sizes of NumPy's BLAS and of OpenMP, set to 1 in the workers' environment.
_ONE_THREAD_VARIABLES = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")


class WorkerError(RuntimeError):
    """A worker process failed: it raised (its traceback is quoted), exited or never started."""


def _send(stream, message):
    """Write one message: its pickle's length (8 bytes, little-endian), then the pickle."""
    data = pickle.dumps(message, protocol=pickle.HIGHEST_PROTOCOL)
    stream.write(_HEADER.pack(len(data)))
    stream.write(data)
    stream.flush()


def _read_exactly(stream, size):
    chunks, left = [], size
    while left:
        chunk = stream.read(left)
        if not chunk:
            raise EOFError("the pipe closed")
        chunks.append(chunk)
        left -= len(chunk)
    return b"".join(chunks)


def _receive(stream):
    """Read one message written by :func:`_send`; EOFError when the other end has closed."""
    (size,) = _HEADER.unpack(_read_exactly(stream, _HEADER.size))
    return pickle.loads(_read_exactly(stream, size))


# ------------------------------------------------------------------------------ shared frame
class SharedFrame:
    """A render's pass images in memory its worker processes write into directly.

    The memory is an anonymous file (``os.memfd_create``, Linux): the parent maps it and keeps
    its descriptor open while the render runs; a worker opens the same file through
    ``/proc/<parent pid>/fd/<descriptor>`` and maps it too. Nothing is ever named in a file
    system, so nothing can be left behind: the memory goes when the last map of it is closed
    (the parent's images, when the result is dropped). Without ``memfd_create`` or ``/proc``
    (macOS, Windows) there is no shared frame, and workers send their rows through the pipe.

    Attributes
    ----------
    images : dict of str to ndarray
        The parent's views of the pass images, (H, W, ...) each.
    spec : tuple
        ``(pid, descriptor, size, layout)`` sent to the workers with the plan; ``layout`` is
        ``[(name, offset, shape, dtype string), ...]``.
    """

    #: Byte alignment of each pass image in the shared memory.
    ALIGNMENT = 64

    def __init__(self, descriptor, images, spec):
        # The descriptor is closed by close(), or when the frame object goes (a render that
        # never ran).
        self._closer = weakref.finalize(self, os.close, descriptor)
        self.images = images
        self.spec = spec

    @classmethod
    def create(cls, layout):
        """A shared frame for ``layout`` [(name, shape, dtype), ...], or None where unsupported.

        Parameters
        ----------
        layout : list of (str, tuple of int, numpy dtype)

        Returns
        -------
        SharedFrame or None
        """
        if not hasattr(os, "memfd_create") or not os.path.isdir(f"/proc/{os.getpid()}/fd"):
            return None
        entries, size = [], 0
        for name, shape, dtype in layout:
            dtype = np.dtype(dtype)
            entries.append((name, size, tuple(shape), dtype.str))
            nbytes = int(np.prod(shape)) * dtype.itemsize
            size += -(-nbytes // cls.ALIGNMENT) * cls.ALIGNMENT
        try:
            descriptor = os.memfd_create("analytic-render", getattr(os, "MFD_CLOEXEC", 0))
        except OSError:
            return None
        try:
            os.ftruncate(descriptor, max(size, 1))
            memory = mmap.mmap(descriptor, max(size, 1))
        except OSError:
            os.close(descriptor)
            return None
        spec = (os.getpid(), descriptor, max(size, 1), entries)
        return cls(descriptor, _views(memory, entries), spec)

    @staticmethod
    def attach(spec):
        """A worker's views of the parent's shared frame ``spec``, or None if it cannot map it.

        Parameters
        ----------
        spec : tuple or None
            :attr:`spec`, as the plan message carries it.

        Returns
        -------
        dict of str to ndarray or None
        """
        if spec is None:
            return None
        pid, descriptor, size, entries = spec
        try:
            handle = os.open(f"/proc/{pid}/fd/{descriptor}", os.O_RDWR)
        except OSError:
            return None
        try:
            memory = mmap.mmap(handle, size)
        except OSError:
            return None
        finally:
            os.close(handle)
        return _views(memory, entries)

    def close(self):
        """Close the descriptor: no worker can map the frame any more (the maps stay).

        A worker that asks later (a tile of a cancelled render still in flight) cannot map it
        and sends its rows through the pipe instead.
        """
        self._closer()


def _views(memory, entries):
    """The pass images of ``entries`` as arrays over ``memory`` (each keeps the map alive)."""
    views = {}
    for name, offset, shape, dtype in entries:
        count = int(np.prod(shape))
        views[name] = np.frombuffer(memory, dtype=dtype, count=count, offset=offset).reshape(shape)
    return views


# ------------------------------------------------------------------------------ worker side
def serve(inbox=None, outbox=None):
    """Run a worker: answer the parent's messages until it says ``exit`` or its pipe closes.

    Messages: ``("plan", key, plan_bytes, shared)`` keeps a plan (no answer) and, where
    ``shared`` names the parent's :class:`SharedFrame`, maps its pass images; ``("tile", key,
    tile)`` answers ``("tile", (tile, began, ended, counts, images))``, ``images`` holding the
    tile's rows of each pass (empty where they were written into the shared frame), or
    ``("error", traceback_text)``; ``("exit",)`` ends the loop.

    Parameters
    ----------
    inbox, outbox : binary file, optional
        The message streams (default: this process's stdin, and a copy of its stdout, whose
        descriptor is then pointed at stderr).
    """
    if inbox is None:
        # The protocol owns the original stdout; anything printed goes to stderr instead.
        inbox = sys.stdin.buffer
        outbox = os.fdopen(os.dup(1), "wb")
        os.dup2(2, 1)
    from .trace import Render

    render, render_key, shared = None, None, None
    _send(outbox, ("ready", os.getpid()))
    while True:
        try:
            message = _receive(inbox)
        except EOFError:
            return
        kind = message[0]
        if kind == "exit":
            return
        try:
            if kind == "plan":
                _, render_key, plan_bytes, spec = message
                render, shared = None, None  # the last render's maps go first
                render = Render(pickle.loads(plan_bytes), threads=1)
                shared = SharedFrame.attach(spec)
                if shared is not None:
                    render._images = shared
                continue
            _, key, tile = message
            if key != render_key:
                raise RuntimeError(f"tile {tile} of render {key} arrived before its plan")
            traced = render._trace_tile(tile)
            start, stop = render.tiles[tile]
            images = (
                {}
                if shared is not None
                else {name: image[start:stop] for name, image in render._images.items()}
            )
            _send(outbox, ("tile", traced[:4] + (images,)))
        except Exception:  # every failure goes back to the parent, quoted
            _send(outbox, ("error", traceback.format_exc()))


# ------------------------------------------------------------------------------ parent side
class _Worker:
    """One worker process, its pipes and the render plan it holds."""

    def __init__(self, executable):
        # Closed in close(): the file outlives this call, as long as the process.
        self.errors = tempfile.TemporaryFile()  # noqa: SIM115
        # One worker is one core's work: its BLAS and OpenMP pools get one thread each (the
        # workers together would otherwise start one pool per core each).
        environment = dict(os.environ, **dict.fromkeys(_ONE_THREAD_VARIABLES, "1"))
        self.process = subprocess.Popen(
            [executable, "-I", "-c", _BOOT, _CORE_NAME, _CORE_DIR],
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            stderr=self.errors,
            close_fds=True,
            env=environment,
        )
        self.render_key = None
        self.started = time.perf_counter()

    def wait_ready(self, timeout=None):
        """Wait for the worker's ``ready`` (it has imported NumPy and the core).

        The reply is read on a helper thread so that a worker that never answers (an
        interpreter that is not what it seemed) is killed after ``timeout`` seconds instead of
        blocking the render (None: :data:`WORKER_START_TIMEOUT`).
        """
        timeout = WORKER_START_TIMEOUT if timeout is None else timeout
        replies = []
        reader = threading.Thread(target=lambda: replies.append(self._reply_or_error()))
        reader.start()
        reader.join(timeout)
        if reader.is_alive():
            self.process.kill()
            reader.join()
            raise self._failure(f"did not say it was ready within {timeout:g} s")
        reply = replies[0]
        if isinstance(reply, WorkerError):
            raise reply
        if reply[0] != "ready":
            raise self._failure(f"started with {reply!r} instead of 'ready'")

    def _reply_or_error(self):
        try:
            return self._reply()
        except WorkerError as error:
            return error

    def trace(self, key, plan_bytes, tile, shared=None):
        """Trace ``tile`` of render ``key`` (sending its plan first if this worker lacks it)."""
        try:
            if self.render_key != key:
                self.render_key = None
                _send(self.process.stdin, ("plan", key, plan_bytes, shared))
                self.render_key = key
            _send(self.process.stdin, ("tile", key, tile))
        except OSError as error:
            raise self._failure(f"could not be sent tile {tile} ({error})") from None
        kind, value = self._reply()
        if kind == "error":
            raise WorkerError(f"render worker {self.process.pid} failed on tile {tile}:\n{value}")
        return value

    def _reply(self):
        try:
            return _receive(self.process.stdout)
        except (EOFError, OSError, pickle.UnpicklingError) as error:
            raise self._failure(f"stopped answering ({error})") from None

    def _failure(self, what):
        try:
            status = self.process.wait(timeout=WORKER_EXIT_TIMEOUT)
        except subprocess.TimeoutExpired:
            self.process.kill()
            status = "killed"
        self.errors.seek(0, os.SEEK_END)
        size = self.errors.tell()
        self.errors.seek(max(0, size - ERROR_TAIL_BYTES))
        tail = self.errors.read().decode("utf-8", "replace").strip()
        return WorkerError(
            f"render worker {self.process.pid} {what}; exit status {status}"
            + (f"; its error output ends:\n{tail}" if tail else "")
        )

    @property
    def alive(self):
        return self.process.poll() is None

    def close(self):
        """Ask the worker to exit; kill it if it has not within the timeout.

        The pipes are closed here, never left to the garbage collector (a dead worker's
        unflushed input would raise there, unseen).
        """
        if self.alive:
            with contextlib.suppress(OSError):
                _send(self.process.stdin, ("exit",))
        for stream in (self.process.stdin, self.process.stdout):
            with contextlib.suppress(OSError):
                stream.close()
        try:
            self.process.wait(timeout=WORKER_EXIT_TIMEOUT)
        except subprocess.TimeoutExpired:
            self.process.kill()
            self.process.wait()
        self.errors.close()


class WorkerPool:
    """Worker processes shared by every render of this interpreter (see the module docstring).

    :meth:`trace` runs in the parent's pool threads: it takes an idle worker, traces one tile
    on it and gives it back; a worker that failed is dropped and replaced on the next call.
    """

    def __init__(self, executable=None):
        self.executable = executable or sys.executable
        self._idle = queue.LifoQueue()
        self._workers = []
        self._lock = threading.Lock()
        #: Seconds the last :meth:`ensure` spent starting workers (0 when none was started).
        self.start_seconds = 0.0

    def ensure(self, count):
        """Have ``count`` live workers (start the missing ones, in parallel).

        Parameters
        ----------
        count : int

        Returns
        -------
        WorkerPool
            The pool itself.

        Raises
        ------
        WorkerError
            When a worker cannot be started.
        """
        with self._lock:
            self._workers = [worker for worker in self._workers if worker.alive]
            missing = count - len(self._workers)
            if missing <= 0:
                self.start_seconds = 0.0
                return self
            began = time.perf_counter()
            # Blender's sys.executable is its Python (since 2.91); never start anything else
            # (a Blender binary given the worker's arguments would open a window).
            name = os.path.basename(self.executable or "").lower()
            if not name.startswith("python"):
                raise WorkerError(
                    f"sys.executable is not a Python interpreter ({self.executable!r})"
                )
            try:
                started = [_Worker(self.executable) for _ in range(missing)]
            except OSError as error:
                raise WorkerError(f"could not start {self.executable}: {error}") from None
            try:
                for worker in started:
                    worker.wait_ready()
            except WorkerError:
                for worker in started:
                    worker.close()
                raise
            self._workers.extend(started)
            for worker in started:
                self._idle.put(worker)
            self.start_seconds = time.perf_counter() - began
            return self

    def trace(self, key, plan_bytes, tile, shared=None):
        """Trace a tile of a render on an idle worker (blocks until one is free).

        Parameters
        ----------
        key : object
            The render's key (a worker keeps the last plan it received).
        plan_bytes : bytes
            The pickled plan (:func:`plan_bytes`).
        tile : int
            The tile's index.
        shared : tuple, optional
            The render's :attr:`SharedFrame.spec`: the worker writes its rows there.

        Returns
        -------
        tuple
            ``(tile, began, ended, counts, images)`` as the worker sent it (see :func:`serve`).
        """
        while True:
            try:
                worker = self._idle.get(timeout=0.5)
                break
            except queue.Empty:
                if self.size == 0:
                    raise WorkerError("no render worker is left (each one failed)") from None
        try:
            traced = worker.trace(key, plan_bytes, tile, shared)
        except WorkerError:
            worker.close()
            with self._lock:
                self._workers = [other for other in self._workers if other is not worker]
            raise
        self._idle.put(worker)
        return traced

    @property
    def pids(self):
        """Process ids of the live workers (for measuring their CPU time).

        Returns
        -------
        list of int
        """
        with self._lock:
            return [worker.process.pid for worker in self._workers if worker.alive]

    @property
    def size(self):
        """The number of live workers."""
        with self._lock:
            return sum(worker.alive for worker in self._workers)

    def close(self):
        """Stop every worker."""
        with self._lock:
            workers, self._workers = self._workers, []
        while not self._idle.empty():
            self._idle.get_nowait()
        for worker in workers:
            worker.close()


_SHARED = []
_SHARED_LOCK = threading.Lock()


def shared_pool(count):
    """The interpreter's :class:`WorkerPool` with at least ``count`` live workers.

    Parameters
    ----------
    count : int

    Returns
    -------
    WorkerPool
    """
    with _SHARED_LOCK:
        if not _SHARED:
            _SHARED.append(WorkerPool())
        return _SHARED[0].ensure(count)


def shutdown():
    """Stop the shared workers (at exit; the add-on calls it when it is unregistered)."""
    with _SHARED_LOCK:
        pools, _SHARED[:] = list(_SHARED), []
    for pool in pools:
        pool.close()


def plan_bytes(plan):
    """The plan pickled for the workers, or None and the reason where it cannot be.

    Parameters
    ----------
    plan : RenderPlan

    Returns
    -------
    (bytes or None, str)
        The pickle and "", or None and why (a surface holding something that cannot be
        pickled, such as a user formula's compiled form).
    """
    try:
        return pickle.dumps(plan, protocol=pickle.HIGHEST_PROTOCOL), ""
    except (pickle.PicklingError, TypeError, AttributeError, RecursionError) as error:
        return None, f"the plan cannot be sent to worker processes ({error})"


atexit.register(shutdown)

"""The kernel cache's key: one digest over every kernel source (trajik._kernels.cache)."""

import os
import shutil
import subprocess
import sys
import textwrap

from trajik._kernels import cache, chain, loop


def test_the_stamp_follows_content_not_file_times(tmp_path):
    for path in cache.KERNELS.glob("*.py"):
        shutil.copy(path, tmp_path / path.name)
    before = cache.digest_of(tmp_path)
    assert before == cache.sources_digest()  # the same sources, elsewhere
    os.utime(tmp_path / "linalg.py", (1.0, 1.0))  # a reinstall: new file times, same bytes
    assert cache.digest_of(tmp_path) == before
    with open(tmp_path / "linalg.py", "a") as fh:  # an edit of one kernel file ...
        fh.write("\n# edited\n")
    # ... changes the stamp of every kernel, the loop's (in another file) included
    assert cache.digest_of(tmp_path) != before


def test_every_kernel_is_stamped_with_the_digest_of_all_sources():
    for dispatcher in (loop._run, chain.fk_one):
        locator = dispatcher._cache._impl.locator
        assert type(locator).__module__ == cache.__name__
        assert locator.get_source_stamp() == cache.sources_digest()
        assert str(cache.cache_dir()) == locator.get_cache_path()  # one directory for all


def test_an_edited_kernel_is_never_loaded_stale_by_a_caller_in_another_file(tmp_path):
    # Two kernel files copied into a package: the caller (b.py) inlines a kernel of a.py. After
    # an edit of a.py alone, the cached caller must not return the old value.
    pkg = tmp_path / "trajik_copy"
    shutil.copytree(cache.KERNELS.parent, pkg / "trajik", ignore=shutil.ignore_patterns(
        "__pycache__", "*.nbi", "*.nbc"))
    kernels = pkg / "trajik" / "_kernels"
    (kernels / "probe_a.py").write_text(textwrap.dedent("""
        from numba import njit

        @njit(cache=True, forceinline=True)
        def value():
            return 1
    """))
    (kernels / "probe_b.py").write_text(textwrap.dedent("""
        from numba import njit
        from trajik._kernels.probe_a import value

        @njit(cache=True)
        def caller():
            return value()
    """))
    env = dict(os.environ, PYTHONPATH=str(pkg), NUMBA_CACHE_DIR=str(tmp_path / "cache"))
    code = "from trajik._kernels.probe_b import caller; print(caller())"

    def run():
        out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True,
                             text=True, check=True)
        return out.stdout.strip()

    assert run() == "1"
    assert run() == "1"  # (from the cache)
    (kernels / "probe_a.py").write_text((kernels / "probe_a.py").read_text().replace(
        "return 1", "return 2"))
    assert run() == "2"


def test_concurrent_saves_of_one_function_keep_every_entry_its_own_code(tmp_path, monkeypatch):
    # Two writers save new entries of one function into one cache at once, each having read
    # the index before the other wrote it (a sleep holds that window open). Numba alone would
    # let the second index drop the first entry, or name the other's data file; under the save
    # lock each sees the last index, and every key loads its own data.
    import threading
    import time

    from numba.core.caching import IndexDataCacheFile

    read = IndexDataCacheFile._load_index

    def slow_read(self):
        overloads = read(self)
        time.sleep(0.2)
        return overloads

    monkeypatch.setattr(IndexDataCacheFile, "_load_index", slow_read)

    def writer(key):
        IndexDataCacheFile(str(tmp_path), "probe-1", "stamp").save(key, f"code of {key}")

    threads = [threading.Thread(target=writer, args=(k,)) for k in ("kind A", "kind B")]
    for th in threads:
        th.start()
    for th in threads:
        th.join()
    monkeypatch.setattr(IndexDataCacheFile, "_load_index", read)
    index = IndexDataCacheFile(str(tmp_path), "probe-1", "stamp")
    assert index.load("kind A") == "code of kind A"
    assert index.load("kind B") == "code of kind B"

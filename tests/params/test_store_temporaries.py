"""Temporary files an interrupted write left behind are removed at the next load."""
from params.store import ParamStore


def test_leftover_temporaries_are_removed_and_the_store_still_loads(tmp_path):
    store = ParamStore(tmp_path)
    store.save({"AHRS_CF_P1": 0.96})
    for pid in (123, 456):
        (tmp_path / f".{store.path.name}.tmp-{pid}").write_bytes(b'{"half a fi')
    other = tmp_path / "unrelated.tmp-1"
    other.write_text("not ours")
    assert store.load().values == {"AHRS_CF_P1": 0.96}
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted([store.path.name, other.name])

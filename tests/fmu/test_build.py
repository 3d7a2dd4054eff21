"""Building the FMUs: outputs in place, rebuilt only when stale, carrying only what runs inside them."""
import zipfile

from ballplate.fmu.build import DIGEST_NAME, adapter_script, build_fmus, source_digest

# what an FMU carries of ballplate: the package __init__, model/ and the adapter base
BUNDLED = {
    "resources/ballplate/__init__.py",
    *(f"resources/ballplate/model/{m}.py" for m in ("__init__", "rolling", "pantograph", "plant", "lq", "schedule", "orientation", "sensor",
                                                     "timestate", "reference")),
    *(f"resources/ballplate/fmu/{m}.py" for m in ("__init__", "slave", "variables", "state", "units",
                                                                    "exit_guard", "structure")),
}


def test_build_is_skipped_when_up_to_date_and_redone_when_forced(fmus, tmp_path):
    first = build_fmus(tmp_path)
    stamps = {m: p.stat().st_mtime_ns for m, p in first.items()}
    again = build_fmus(tmp_path)
    assert {m: p.stat().st_mtime_ns for m, p in again.items()} == stamps
    forced = build_fmus(tmp_path, force=True)
    assert all(p.stat().st_mtime_ns != stamps[m] for m, p in forced.items())


def test_each_fmu_carries_exactly_the_model_and_the_adapter_base_and_its_script(fmus):
    for model, script in (("BallPlatePlant", "ballplate_plant.py"), ("TimeStateController", "timestate_controller.py")):
        with zipfile.ZipFile(fmus[model]) as z:
            names = set(z.namelist())
        ours = {n for n in names if n.startswith("resources/ballplate/")}
        assert ours == BUNDLED, sorted(ours ^ BUNDLED)
        assert f"resources/{script}" in names and f"binaries/linux64/{model}.so" in names
        assert not any("__pycache__" in n for n in names)


def test_the_digest_covers_the_script_and_the_bundled_files(fmus):
    for model in ("BallPlatePlant", "TimeStateController"):
        with zipfile.ZipFile(fmus[model]) as z:
            assert z.read(DIGEST_NAME).decode() == source_digest(adapter_script(model))
    assert source_digest(adapter_script("BallPlatePlant")) != source_digest(adapter_script("TimeStateController"))

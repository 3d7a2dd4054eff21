"""Building the FMUs: outputs in place, rebuilt only when stale."""
import zipfile

from ballplate.build import DIGEST_NAME, FMU_SRC, build_fmus, source_digest


def test_build_is_skipped_when_up_to_date_and_redone_when_forced(fmus, tmp_path):
    first = build_fmus(tmp_path)
    stamps = {m: p.stat().st_mtime_ns for m, p in first.items()}
    again = build_fmus(tmp_path)
    assert {m: p.stat().st_mtime_ns for m, p in again.items()} == stamps
    forced = build_fmus(tmp_path, force=True)
    assert all(p.stat().st_mtime_ns != stamps[m] for m, p in forced.items())


def test_fmus_carry_the_package_and_the_digest_of_their_sources(fmus):
    with zipfile.ZipFile(fmus["BallPlatePlant"]) as z:
        names = z.namelist()
        assert z.read(DIGEST_NAME).decode() == source_digest(FMU_SRC / "ballplate_plant.py")
    assert "resources/ballplate/plant.py" in names and "resources/ballplate_plant.py" in names
    assert "binaries/linux64/BallPlatePlant.so" in names

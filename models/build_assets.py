"""Write every generated file under models/ (STL assets from dem.geometry, model variants, scenes).

Run from the repository root: ``python models/build_assets.py``. tests/test_models.py checks that
the committed files equal a fresh generation byte for byte.
"""

from twin.model_builders import MODELS_DIR, generated_files


def main() -> None:
    for relative, content in sorted(generated_files().items()):
        path = MODELS_DIR / relative
        path.parent.mkdir(parents=True, exist_ok=True)
        if not path.exists() or path.read_bytes() != content:
            path.write_bytes(content)
            print(f"wrote {path.relative_to(MODELS_DIR.parent)} ({len(content)} bytes)")


if __name__ == "__main__":
    main()

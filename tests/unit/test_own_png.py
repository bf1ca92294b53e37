"""A PNG quad_vtol drew is told from a user's image by its ``Software`` text chunk
(``paths.is_own_png``): the rule every command that replaces an earlier figure keeps."""

from __future__ import annotations

import io

from quad_vtol.paths import PNG_METADATA, PNG_OUTPUT, is_own_png

from ..conftest import png_bytes

STAMP = next(iter(PNG_METADATA.items()))


def test_a_figure_saved_with_the_stamp_is_quad_vtols_and_matplotlibs_own_is_not():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig = plt.figure(figsize=(1, 1))
    stamped, plain = io.BytesIO(), io.BytesIO()
    fig.savefig(stamped, format="png", dpi=10, metadata=PNG_METADATA)
    fig.savefig(plain, format="png", dpi=10)
    plt.close(fig)
    assert is_own_png(stamped.getvalue()[:PNG_OUTPUT.head_bytes])
    assert not is_own_png(plain.getvalue()[:PNG_OUTPUT.head_bytes])   # "Matplotlib version..."


def test_the_stamp_counts_in_any_text_chunk_before_the_image_data_and_nowhere_else():
    assert is_own_png(png_bytes(STAMP))
    assert is_own_png(png_bytes(("Title", "my plot"), STAMP))      # after another chunk
    assert not is_own_png(png_bytes())                            # a bare PNG: a user's
    assert not is_own_png(png_bytes(STAMP, text_after_data=True))  # after IDAT
    assert not is_own_png(png_bytes(("Software", "quad_vtolx")))   # the whole text, exactly
    assert not is_own_png(png_bytes(("Comment", "quad_vtol")))     # under its keyword
    assert not is_own_png(png_bytes(STAMP)[1:])                    # no PNG signature
    assert not is_own_png(png_bytes(STAMP)[:40])                   # cut inside the chunk
    assert not is_own_png(b"")

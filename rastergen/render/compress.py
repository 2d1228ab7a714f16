"""Block compression of the surface maps on the CPU, for formats llvmpipe decodes but
cannot encode: ETC2 RGBA8 (``etcpak``) and ASTC 4x4 LDR (``astc-encoder-py``, fastest
preset). Opt-in (``RasterRenderer(surface_compression="etc2" | "astc")``, the
``compression`` extra); measured by ``tools/bench_compression.py``."""

from __future__ import annotations

from collections.abc import Callable

import cv2
import numpy as np

from rastergen.render.frame import RenderError

#: GL internal format of each CPU-encoded variant
FORMATS = {"etc2": 0x9278, "astc": 0x93B0}  # COMPRESSED_RGBA8_ETC2_EAC, RGBA_ASTC_4x4
BLOCK = 4  # texels per block side, both formats


def encoder(variant: str) -> Callable[[np.ndarray], bytes]:
    """A function from an (H, W, 4) uint8 level to its blocks (the level padded to
    whole blocks by repeating its last row and column)."""
    try:
        if variant == "etc2":
            import etcpak

            def raw(image: np.ndarray) -> bytes:
                return bytes(
                    etcpak.compress_etc2_rgba(image.tobytes(), image.shape[1], image.shape[0])
                )

        else:
            import astc_encoder as astc

            ctx = astc.ASTCContext(
                astc.ASTCConfig(astc.ASTCProfile.LDR, 4, 4, 1, astc.ASTCQualityPreset.FASTEST), 2
            )

            def raw(image: np.ndarray) -> bytes:
                h, w = image.shape[:2]
                img = astc.ASTCImage(astc.ASTCType.U8, w, h, 1, image.tobytes())
                return bytes(ctx.compress(img, astc.ASTCSwizzle()))

    except ImportError:
        raise RenderError(
            f"surface_compression {variant!r} needs its encoder: "
            "pip install 'rastergen[compression]' (etcpak, astc-encoder-py)"
        ) from None

    def encode(level: np.ndarray) -> bytes:
        h, w = level.shape[:2]
        ph, pw = -(-h // BLOCK) * BLOCK, -(-w // BLOCK) * BLOCK
        padded = cv2.copyMakeBorder(level, 0, ph - h, 0, pw - w, cv2.BORDER_REPLICATE)
        return raw(np.ascontiguousarray(padded.reshape(ph, pw, 4)))

    return encode

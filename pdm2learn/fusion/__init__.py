"""Fusion of the OA and US distances into one reading."""

from pdm2learn.fusion._modality_fusion import ModalityFusion

__all__ = ["ModalityFusion"]

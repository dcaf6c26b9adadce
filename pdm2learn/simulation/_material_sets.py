"""The paper's groups of material targets (§V-C), by name."""

__all__ = ["MATERIAL_SETS"]

# §V-C: "normal daily objects" (acrylic and paper coated with black ink),
# aluminium sheets of the paper's thickness labels (µm assumed) and the block,
# and the eight optically/acoustically challenging targets.
MATERIAL_SETS = {
    "daily": ("black_acrylic", "aluminium_block", "black_paper", "black_rubber",
              "steel"),
    "thickness": ("aluminium_2um", "aluminium_13um", "aluminium_27um",
                  "aluminium_82um", "aluminium_157um", "aluminium_635um",
                  "aluminium_block"),
    "challenging": ("glass", "clear_acrylic", "pet", "pdms", "fabric",
                    "black_foam", "thin_paper", "tint_film"),
}  # fmt: skip

"""The physical character: a humanoid built from a body shape (see :mod:`.builder`)."""

from mocon.character.builder import (
    CANONICAL_TO_WORLD,
    Character,
    Link,
    build_character,
    character_config,
    character_from_arrays,
)

__all__ = [
    "CANONICAL_TO_WORLD",
    "Character",
    "Link",
    "build_character",
    "character_config",
    "character_from_arrays",
]

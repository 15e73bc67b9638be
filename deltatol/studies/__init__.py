"""The papers' studies: pure computations returning result objects; files and figures apart."""

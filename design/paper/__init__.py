"""The paper's printed claims, and the ledger entries that decide them."""

"""Prescribed-time observer node (Lemma 2, Holloway and Krstic) publishing the state estimate."""

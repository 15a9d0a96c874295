"""Uniaxial compression in YADE: the specimen's lateral radius and its start from the packing's forces."""

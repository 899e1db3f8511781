-- 003_jam_resume: where an attempt resumed a jam. An attempt that starts with no shear
-- checkpoint but a jam checkpoint on disk resumes the jam from the DEM step its user block
-- names (schema/checkpoint.md); resumed_from_step stays NULL then. Applied once, in one
-- transaction, when PRAGMA user_version < 3.
ALTER TABLE attempts ADD COLUMN resumed_from_jam_step INTEGER;

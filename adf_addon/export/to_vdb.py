def adf_to_vdb(*a, **k): raise NotImplementedError

"""Post-processing of HDF5 results: probes, analytic references, comparison plots."""

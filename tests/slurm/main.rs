//! Shards, merge and Slurm: the scripts without a cluster, and a real single-node Slurm
//! when `ADCS_MC_SLURM_TEST=1`. One test binary; each other file of this folder is a
//! module (`cargo test --test slurm slurm_scripts::` runs one).

mod slurm_cluster;
mod slurm_scripts;

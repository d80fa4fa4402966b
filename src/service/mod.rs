//! Placeholder in the lead's worktree (never committed from here).
#[derive(Debug, Clone, clap::Args)]
pub struct ServeArgs {}
pub fn serve(_args: ServeArgs) -> anyhow::Result<()> {
    anyhow::bail!("not in this worktree")
}

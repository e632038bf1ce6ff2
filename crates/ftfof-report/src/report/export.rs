//! Section "Controller export".

use super::*;

pub(super) fn export(run: &Run<'_>) -> String {
    let dir = run.dir.join("export");
    if let Some((_, _, message)) = unfinished_stages(&run.manifest)
        .into_iter()
        .find(|(n, st, _)| n == "export" && st == "failed")
    {
        return na(&format!(
            "the export stage failed: {}",
            relative_msg(run.dir, &message)
        ));
    }
    let Ok(rd) = std::fs::read_dir(&dir) else {
        return na(
            "export/ is missing (run `ftfof export --trajectory RUN/optimize/selected.trajectory.json`)",
        );
    };
    let mut files: Vec<(String, u64)> = rd
        .filter_map(|e| e.ok())
        .filter(|e| e.file_type().map(|t| t.is_file()).unwrap_or(false))
        .map(|e| {
            (
                e.file_name().to_string_lossy().into_owned(),
                e.metadata().map(|m| m.len()).unwrap_or(0),
            )
        })
        .filter(|(n, _)| !n.starts_with('.'))
        .collect();
    files.sort();
    if files.is_empty() {
        return na("export/ is empty");
    }
    let mut s = para(
        "The optimum at the controller rate, for the robot: trajectory.csv (Cartesian and joint \
         space) and joint_trajectory.json (a ROS 2 JointTrajectory).",
    );
    let rows: Vec<Vec<String>> = files
        .iter()
        .map(|(n, b)| vec![format!("export/{n}"), b.to_string()])
        .collect();
    s.push_str(&html_table(&["file", "bytes"], &rows));
    for want in ["trajectory.csv", "joint_trajectory.json"] {
        if !files.iter().any(|(n, _)| n == want) {
            s.push_str(&na(&format!("export/{want}")));
        }
    }
    s
}

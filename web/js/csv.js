// CSV cells for the files the tablet offers: quoted, and defused for spreadsheets. The same rule
// as the daemon's /audit.csv (server/daemon/src/api/audit_routes.cpp), tested by tests/web/csv_test.mjs.

/// What a spreadsheet reads as the start of a formula: = + - @, and TAB, CR or LF, which it
/// trims before looking (OWASP, "CSV injection").
const FORMULA_START = /^[=+\-@\t\r\n]/;

/// `value` as one quoted CSV cell; a cell that would start a formula starts with ' instead.
export function csvCell(value) {
  const text = String(value ?? "");
  return `"${FORMULA_START.test(text) ? "'" : ""}${text.replaceAll('"', '""')}"`;
}
